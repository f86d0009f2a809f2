"""Settings of ``dmpkit reproduce`` from the command line: ``--set NAME=VALUE`` and ``--seeds N``.

Each experiment declares its settable parameters once (``settings`` on the class); these tests
check the parsing and the refusals against that declaration, the ``--help`` listing, and that a
value set on the command line reaches the run and ``results.json``.
"""

from __future__ import annotations

import inspect
import json

import pytest

from dmpkit.cli import main
from dmpkit.experiments.registry import experiment_class, experiment_names
from dmpkit.experiments.settings import (
    Setting,
    parse_assignments,
    settings_help,
    settings_of,
    used_settings,
)
from dmpkit.interface.reproduce import experiment_params


def test_a_setting_parses_its_type_and_range():
    tempo = Setting("tempo_bpm", "float", 120.0, "tempo", low=0.0, open_low=True, param="tempo")
    assert tempo.parse(" 90 ") == 90.0
    for bad in ("abc", "0", "-5", "nan", "inf", ""):
        with pytest.raises(ValueError, match="--set tempo_bpm: expected a number"):
            tempo.parse(bad)
    bars = Setting("bars", "int", 3, "bars", low=3)
    assert bars.parse("4") == 4
    for bad in ("2", "4.5", "four"):
        with pytest.raises(ValueError, match="--set bars: expected a whole number"):
            bars.parse(bad)
    flag = Setting("video", "bool", True, "video")
    assert flag.parse("no") is False and flag.parse("True") is True
    with pytest.raises(ValueError, match="true or false"):
        flag.parse("maybe")
    speeds = Setting("speeds", "floats", (1.0,), "speeds", low=0.0, open_low=True)
    assert speeds.parse("6, 7.5") == (6.0, 7.5)
    with pytest.raises(ValueError, match="--set speeds"):
        speeds.parse("6,-1")
    with pytest.raises(ValueError, match="kind"):
        Setting("x", "complex", 0, "x")


def test_every_declared_setting_is_a_constructor_keyword_and_records_its_value():
    for name in experiment_names():
        cls = experiment_class(name)
        keywords = inspect.signature(cls).parameters
        declared = settings_of(cls)
        assert declared, f"{name} declares no settings"
        for quick in (True, False):
            used = used_settings(cls(quick=quick))
            assert list(used) == [s.name for s in declared]
            for s in declared:
                assert s.keyword in keywords, (name, s.name)
                if s.default is not None:
                    assert used[s.name] == (list(s.default) if s.kind == "floats" else s.default)
        seeds = getattr(cls, "seeds_setting", None)
        assert seeds is None or seeds in [s.name for s in declared]


def test_a_set_value_reaches_the_experiment():
    cls = experiment_class("drumming")
    params = parse_assignments(cls, ["tempo_bpm=90", "bars=4", "video=false"])
    assert params == {"tempo": 90.0, "bars": 4, "video": False}
    used = used_settings(cls(quick=True, **params))
    assert used["tempo_bpm"] == 90.0 and used["bars"] == 4 and used["video"] is False
    assert used["tempo_after_bpm"] == 150.0
    bouncing = experiment_class("bouncing")(quick=True, **parse_assignments(
        experiment_class("bouncing"), ["alpha=0.8", "g_reduced=0.5"]))
    assert bouncing.alpha == 0.8 and used_settings(bouncing)["g_reduced"] == 0.5
    assert bouncing.gravities["reduced"] == pytest.approx(0.5 * 9.81)


def test_unknown_names_bad_text_and_repeats_are_refused():
    cls = experiment_class("drumming")
    with pytest.raises(ValueError, match=r"no setting 'tempo'; valid names: tempo_bpm, "):
        parse_assignments(cls, ["tempo=90"])
    for bad in ("tempo_bpm", "=90", 90):
        with pytest.raises(ValueError, match="NAME=VALUE"):
            parse_assignments(cls, [bad])
    with pytest.raises(ValueError, match="given twice"):
        parse_assignments(cls, ["tempo_bpm=90", "tempo_bpm=100"])
    with pytest.raises(ValueError, match=r"valid names: drumming: tempo_bpm.*coupling: n_trials"):
        experiment_params(["drumming", "coupling"], ["model_error=0.2"])


def test_a_name_applies_to_every_selected_experiment_that_declares_it():
    params = experiment_params(["all"], ["seed=5", "tempo_bpm=100"])
    assert params["drumming"] == {"tempo": 100.0}
    for name in ("tennis", "bouncing", "coupling", "poses"):
        assert params[name] == {"seed": 5}
    assert params["drawing"] == {} and params["policy"] == {}


def test_seeds_go_to_experiments_with_seeded_trials_and_are_refused_elsewhere():
    assert experiment_params(["policy"], seeds=3) == {"policy": {"n_seeds": 3}}
    everything = experiment_params(["all"], seeds=4)
    assert everything["policy"] == {"n_seeds": 4} and everything["drumming"] == {}
    with pytest.raises(ValueError, match=r"drumming runs no seeded trials.*that do: policy"):
        experiment_params(["drumming"], seeds=10)
    with pytest.raises(ValueError, match="drumming runs no seeded trials"):
        experiment_params(["policy", "drumming"], seeds=10)
    with pytest.raises(ValueError, match="twice"):
        experiment_params(["policy"], ["n_seeds=2"], seeds=3)
    for bad in (0, -1, True, 2.5):
        with pytest.raises(ValueError, match="--seeds must be a whole number"):
            experiment_params(["policy"], seeds=bad)


def test_help_lists_the_settings_of_the_named_experiment(capsys):
    with pytest.raises(SystemExit) as info:
        main(["reproduce", "drumming", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "--set NAME=VALUE" in out and "--seeds N" in out
    cls = experiment_class("drumming")
    for s in settings_of(cls):
        assert s.name in out and f"default {s.shown_default()}" in out
    assert settings_help(cls) in out
    assert "coupling settings" not in out
    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    out = capsys.readouterr().out
    for name in experiment_names():
        assert f"{name} settings (--set NAME=VALUE):" in out
    assert "--seeds N sets n_seeds" in out


def test_cli_refusals_are_one_line_and_list_the_valid_names(tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["reproduce", "drumming", "--set", "tempo=90", "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "valid names" in err and "tempo_bpm" in err
    assert main(["reproduce", "drumming", "--seeds", "10", "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no seeded trials" in err
    assert main(["reproduce", "coupling", "--set", "n_trials=0", "-o", str(out)]) == 1
    assert "--set n_trials: expected a whole number (>= 1), got '0'" in capsys.readouterr().err
    assert not out.exists()  # nothing is run (or written) before every setting is checked


@pytest.mark.slow
def test_a_quick_run_uses_and_records_the_set_values(tmp_path, capsys):
    out = tmp_path / "report"
    argv = ["reproduce", "coupling", "--quick", "--no-progress", "-o", str(out),
            "--set", "n_trials=7", "--set", "seed=3"]
    assert main(argv) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["set"] == ["n_trials=7", "seed=3"] and results["seeds"] is None
    coupling = results["experiments"]["coupling"]
    assert coupling["settings"] == {"n_trials": 7, "seed": 3}
    assert coupling["numbers"]["n_trials"] == 7  # the run used it, not only the record
    page = (out / "index.html").read_text()
    assert "n_trials=7, seed=3</b><span>settings" in page
    assert "Settings: <code>n_trials=7, seed=3</code>" in page
