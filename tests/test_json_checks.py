"""The checks every JSON file reader shares (model files and policy-search states)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmpkit.data.jsonfile import check_keys, is_json_number, json_floats, parse_json, short_repr


def test_parse_json_refuses_non_finite_constants_and_repeated_keys():
    assert parse_json('{"a": [1, 2.5]}') == {"a": [1, 2.5]}
    for constant in ("NaN", "Infinity", "-Infinity"):
        with pytest.raises(ValueError, match=f"{constant} is not allowed"):
            parse_json(f'{{"a": {constant}}}')
    with pytest.raises(ValueError, match="key 'a' appears twice"):
        parse_json('{"a": 1, "b": {"c": 2}, "a": 3}')
    with pytest.raises(json.JSONDecodeError):
        parse_json("{oops}")


def test_check_keys_names_the_missing_then_the_unexpected_keys():
    section = {"a": 1, "b": 2}
    assert check_keys(section, ["a", "b"], "s") is section
    assert check_keys({"a": 1}, ["a", "b"], "s", optional=["b"]) == {"a": 1}
    with pytest.raises(ValueError, match=r"^s: missing key\(s\) 'c', 'd'$"):
        check_keys(section, ["a", "b", "c", "d"], "s")
    with pytest.raises(ValueError, match=r"^unexpected key\(s\) 'b'$"):
        check_keys(section, ["a"])
    with pytest.raises(ValueError, match="s must be a JSON object, got list"):
        check_keys([1], ["a"], "s")


def test_json_floats_reads_rectangular_finite_numbers_only():
    np.testing.assert_array_equal(json_floats([[1, 2], [3, 4.5]], "x", 2), [[1, 2], [3, 4.5]])
    assert json_floats([1, 2], "x", 1).dtype == np.float64
    cases = [
        ([[1, 2], [3]], 2, "ragged"),
        ([1, [2]], 1, "must hold numbers"),
        ([True, 1], 1, "must hold numbers, found True"),
        (["1"], 1, "must hold numbers"),
        ([1, 2], 2, "2-D list of numbers"),
        ([1e999], 1, "NaN or infinite"),
        ([10**400], 1, "too large for a float"),
    ]
    for value, ndim, message in cases:
        with pytest.raises(ValueError, match=message):
            json_floats(value, "x", ndim)
    # finite=False leaves the check to the caller.
    assert np.isinf(json_floats([1e999], "x", 1, finite=False)[0])


def test_json_floats_with_several_depths_takes_the_first_elements_depth():
    assert json_floats([1.0, 2.0], "c", (1, 2)).shape == (2,)
    assert json_floats([[1.0, 0.0], [0.0, 1.0]], "c", (1, 2)).shape == (2, 2)
    with pytest.raises(ValueError, match=r"c must hold numbers, found \[1.0\]"):
        json_floats([[[1.0]]], "c", (1, 2))


def test_numbers_and_short_reprs():
    assert is_json_number(1) and is_json_number(1.5)
    assert not is_json_number(True) and not is_json_number("1") and not is_json_number(None)
    assert short_repr("x") == "'x'"
    long = short_repr("y" * 200)
    assert len(long) < 70 and "202 characters" in long


def test_both_readers_refuse_a_repeated_key_naming_their_file(tmp_path):
    from dmpkit.data.modelfile import load_model
    from dmpkit.policy.search import load_search

    path = tmp_path / "twice.json"
    path.write_text('{"format": "x", "format": "y"}')
    for load in (load_model, load_search):
        with pytest.raises(ValueError, match=r"twice\.json.*key 'format' appears twice"):
            load(path)
