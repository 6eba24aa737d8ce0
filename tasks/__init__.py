"""Newton task environments (installed as ``dexmani_warp.tasks``)."""
