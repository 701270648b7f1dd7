"""The scenario scripts, installed with the package as ``heaptransient.scenario_scripts``.

Each ``NAME.py`` here is a standalone script (``python scenarios/NAME.py`` or
``heaptransient run NAME``); this file only makes the folder a package so that
``pip install`` ships it (see ``[tool.setuptools]`` in pyproject.toml) and
:mod:`heaptransient.scenarios` can find it with :mod:`importlib.resources`.
Names starting with ``_`` are not scenarios.
"""
