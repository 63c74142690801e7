"""The installed package: the native extension is stripped (no debug info,
no symbol table) and a stub file ships with it."""

from pathlib import Path

import zfd

# Stripped, the extension is 3.9 MB (2026-12-17, x86_64 Linux); with the
# release profile's line tables (debug = 1) it was 45.8 MB. 10 MB leaves room
# for the code to grow and fails as soon as debug info is back.
MAX_SO_BYTES = 10_000_000


def test_extension_is_stripped():
    so = Path(zfd._zfd.__file__)
    size = so.stat().st_size
    assert size < MAX_SO_BYTES, f"{so.name} is {size / 1e6:.1f} MB: is it stripped (pyproject [tool.maturin] strip)?"


def test_stubs_ship_with_the_package():
    pkg = Path(zfd.__file__).parent
    assert (pkg / "_zfd.pyi").stat().st_size > 1000
    assert (pkg / "py.typed").exists()
