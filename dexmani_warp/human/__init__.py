"""Human rotation demonstrations: recording format (HDF5), glove tactile rule, hand kinematics, labels,
windowed dataset, synthetic generator (``python -m dexmani_warp.human.synth``) and validation
(``python -m dexmani_warp.human.validate``). See docs/human_data.md.

Submodules are imported on first use, so ``python -m dexmani_warp.human.<tool>`` stays clean."""

from importlib import import_module

_EXPORTS = {
    "FORMAT_VERSION": "format",
    "Recording": "format",
    "RecordingFile": "format",
    "RecordingFormatError": "format",
    "read_recording": "format",
    "write_recording": "format",
    "HumanWindowDataset": "dataset",
    "LabelConfig": "labels",
    "load_labels": "labels",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
