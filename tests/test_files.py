"""Cache files are read only when whole and made for the same key (`util.files`)."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp.util.files import read_cached_arrays


@pytest.fixture
def cache(tmp_path):
    path = tmp_path / "c.npz"
    np.savez(path, key=np.array("k1"), a=np.arange(6.0).reshape(2, 3), b=np.array(2.5))
    return path


def test_a_whole_file_of_the_same_key_gives_its_arrays(cache):
    data = read_cached_arrays(cache, "k1", ("a", "b"))
    assert np.array_equal(data["a"], np.arange(6.0).reshape(2, 3)) and float(data["b"]) == 2.5


@pytest.mark.parametrize("damage", ["missing", "other key", "missing name", "truncated",
                                    "garbage"])
def test_anything_else_gives_none(cache, damage):
    names = ("a", "b")
    key = "k1"
    if damage == "missing":
        cache.unlink()
    elif damage == "other key":
        key = "k2"
    elif damage == "missing name":
        names = ("a", "c")
    elif damage == "truncated":
        cache.write_bytes(cache.read_bytes()[:60])
    else:
        cache.write_bytes(b"not a zip file at all")
    assert read_cached_arrays(cache, key, names) is None
