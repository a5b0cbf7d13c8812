"""The package's CLI entries: registered, and bad input gives a clear error and exit code 2."""

import pytest

from anchoring.cli import main


def test_train_detector_and_bench_are_registered(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train-detector", "--help"])
    assert exit_info.value.code == 0
    assert "--scenario" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["bench", "detector", "--help"])
    assert "--json" in capsys.readouterr().out


def test_missing_scenario_is_a_clear_error(tmp_path, capsys):
    assert main(["train-detector", "--scenario", str(tmp_path / "nope.yaml"), "--out", str(tmp_path)]) == 2
    assert "nope.yaml" in capsys.readouterr().err


def test_unknown_symbol_is_a_clear_error(tmp_path, capsys):
    code = main(["train-detector", "--scenario", "scenarios/demo.yaml", "--out", str(tmp_path), "--symbols", "unicorn"])
    assert code == 2
    assert "unicorn" in capsys.readouterr().err


def test_a_negative_look_alike_count_is_a_clear_error(tmp_path, capsys):
    code = main(["train-detector", "--scenario", "scenarios/demo.yaml", "--out", str(tmp_path), "--look-alikes", "-1"])
    assert code == 2 and "--look-alikes must be 0 or more" in capsys.readouterr().err


def test_bench_with_missing_models_is_a_clear_error(tmp_path, capsys):
    assert main(["bench", "detector", "--models", str(tmp_path), "--json"]) == 2
    assert "no detector model file" in capsys.readouterr().err
