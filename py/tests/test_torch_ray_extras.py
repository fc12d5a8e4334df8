"""The optional extras fail to import with a message naming the extra to install."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    ("module", "dep", "extra"), [("gvln.torch", "torch", "gvln[torch]"), ("gvln.ray", "ray", "gvln[ray]")]
)
def test_missing_extra_is_a_clear_import_error(module: str, dep: str, extra: str) -> None:
    # sys.modules[dep] = None makes `import dep` raise ImportError, as on a machine without it
    code = (
        f"import sys; sys.modules[{dep!r}] = None\ntry:\n    import {module}\nexcept ImportError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert f"pip install {extra}" in out
