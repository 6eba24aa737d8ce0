"""Shared by every test folder: pytest puts this folder on ``sys.path`` because it holds a conftest.py,
so any test imports the helpers here (``from script_loader import load_script``)."""
