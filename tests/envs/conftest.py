"""Make ``import envs`` mean the top-level package, never this test folder.

tests/conftest.py puts tests/ on sys.path; tests/envs (no __init__.py) would
then shadow the real ``envs`` package as a namespace package. A regular
package found anywhere on sys.path beats a namespace portion, so putting the
repository root on sys.path is enough, unless the shadow was imported already.
"""

import importlib
import sys
from pathlib import Path

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)
_mod = sys.modules.get("envs")
if _mod is not None and getattr(_mod, "__file__", None) is None:
    for _name in [n for n in sys.modules if n == "envs" or n.startswith("envs.")]:
        del sys.modules[_name]
importlib.import_module("envs")
