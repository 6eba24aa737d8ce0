"""Asset paths and finger-slot names shared by the RL tests.

The Allegro URDF is a vendor file outside the repository (``<repo>/../shared/assets/hands``); tests that
need it take the ``allegro_model`` fixture (or call ``require_allegro``), which skips when it is absent.
"""

import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
ALLEGRO_URDF = str(REPO.parent / "shared" / "assets" / "hands" / "allegro_hand" / "allegro_hand_right.urdf")
# thumb, index, middle, ring, little (Allegro has no little finger)
ALLEGRO_TIPS = ("link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip", None)


def require_allegro() -> str:
    """``ALLEGRO_URDF``; skips the calling test when the shared vendor assets are not next to the repo."""
    if not pathlib.Path(ALLEGRO_URDF).is_file():
        pytest.skip(f"{ALLEGRO_URDF} not present (vendor assets live in <repo>/../shared)")
    return ALLEGRO_URDF
