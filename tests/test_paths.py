"""l3_common.paths: request paths confined to a data directory (issue 16)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from l3_common.paths import MAX_NAME_BYTES, PathRefused, confined

ROOT = Path("/nonexistent-l3-data")  # confined() reads nothing but symbolic links on the way
NAME = st.text(st.characters(codec="utf-8", exclude_characters="/\0"), min_size=1, max_size=20).filter(
    lambda n: n not in (".", "..")
)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(NAME, min_size=1, max_size=6))
def test_a_relative_path_without_dotdot_lands_inside(parts):
    target = confined(ROOT, "/".join(parts))
    assert target.is_relative_to(ROOT) and target != ROOT
    assert target == ROOT / os.path.join(*parts)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(NAME, max_size=3), st.lists(NAME, max_size=3))
def test_any_dotdot_component_is_refused(before, after):
    with pytest.raises(PathRefused, match=r"'\.\.'"):
        confined(ROOT, "/".join([*before, "..", *after]))


@pytest.mark.parametrize(
    ("path", "rule"),
    [
        ("/etc/passwd", "absolute path"),
        ("", "empty path"),
        ("a\0b", "NUL"),
        ("x" * (MAX_NAME_BYTES + 1), "longer than 255 bytes"),
        ("é" * 128, "longer than 255 bytes"),  # 256 bytes in UTF-8, 128 characters
        ("d/" * 2100, "longer than 4096 bytes"),
        (".", "the data directory itself"),
    ],
)
def test_each_rule_names_itself(tmp_path, path, rule):
    with pytest.raises(PathRefused, match=rule):
        confined(tmp_path, path)


def test_a_tilde_is_a_name_inside_not_a_home_directory(tmp_path):
    assert confined(tmp_path, "~/x.csv") == tmp_path.resolve() / "~" / "x.csv"


def test_a_symbolic_link_out_of_the_data_directory_is_refused(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "up").symlink_to(tmp_path)
    (tmp_path / "data" / "inner").symlink_to(tmp_path / "data")
    assert confined(tmp_path / "data", "inner/x.csv") == (tmp_path / "data" / "x.csv").resolve()
    with pytest.raises(PathRefused, match="outside the data directory"):
        confined(tmp_path / "data", "up/x.csv")
