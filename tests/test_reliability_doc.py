"""docs/reliability.md: every test its table names exists."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_every_named_test_exists():
    text = (ROOT / "docs" / "reliability.md").read_text(encoding="utf-8")
    refs = re.findall(r"`(tests/[\w/]+\.py)(?:::(\w+))?`", text)
    assert len(refs) > 20
    for path, name in refs:
        src = (ROOT / path).read_text(encoding="utf-8")
        assert not name or re.search(rf"^def {name}\(", src, re.M), f"{path}::{name} (docs/reliability.md)"
