"""Puts ``tests/`` on ``sys.path`` (pytest's rootdir conftest), so every suite imports the shared
``helpers`` module (``tests/helpers.py``)."""
