"""The shared command-line pieces: one-line errors, help that shows defaults once."""

from __future__ import annotations

import pytest

from hiercpg.cli import ArgumentParser


def test_help_shows_each_default_once() -> None:
    parser = ArgumentParser(prog="x")
    parser.add_argument("--num_envs", type=int, default=100, help="robots")
    parser.add_argument("--checkpoint", help="a policy (default: the committed one)")
    text = parser.format_help()
    assert "robots (default: 100)" in text
    assert "(default: the committed one)" in text and "(default: None)" not in text


def test_a_bad_flag_is_one_error_line_with_exit_code_2(capsys) -> None:
    parser = ArgumentParser(prog="x")
    parser.add_argument("--num_envs", type=int, default=1)
    with pytest.raises(SystemExit) as exit_info:
        parser.parse_args(["--num_envs", "many"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.startswith("error: x: ") and err.count("\n") == 1


def test_json_rows_are_strict_json_with_null_for_what_was_not_measured() -> None:
    import json

    from hiercpg.cli import json_line

    line = json_line({"vx": 1.5, "mean_vx": float("nan"), "falls": 2})
    assert json.loads(line) == {"vx": 1.5, "mean_vx": None, "falls": 2} and "NaN" not in line


@pytest.mark.parametrize(
    ("raised", "code", "line"),
    [
        (ValueError("bad course"), 2, "error: bad course"),
        (KeyboardInterrupt(), 130, "interrupted"),
    ],
)
def test_every_tool_body_ends_bad_input_and_ctrl_c_with_one_line(capsys, raised, code, line) -> None:
    from hiercpg.cli import one_line_errors

    with pytest.raises(SystemExit) as exit_info, one_line_errors():
        raise raised
    err = capsys.readouterr().err
    assert exit_info.value.code == code and err == line + "\n"


def test_durations_must_be_positive(capsys) -> None:
    from hiercpg.cli import positive_float

    parser = ArgumentParser(prog="play.py")
    parser.add_argument("--duration", type=positive_float, default=10.0)
    assert parser.parse_args(["--duration", "0.5"]).duration == 0.5
    for bad in ("-5", "0", "nan"):
        with pytest.raises(SystemExit):
            parser.parse_args(["--duration", bad])
        assert "--duration: must be a finite number above 0" in capsys.readouterr().err


def test_no_cuda_driver_warning_on_a_machine_without_one() -> None:
    import ctypes.util
    import subprocess
    import sys

    if ctypes.util.find_library("cuda") is not None:
        pytest.skip("this machine has a CUDA driver")
    code = "import hiercpg, warp; warp.zeros(1, device='cpu'); print('ok')"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.stdout.strip() == "ok" and "CUDA" not in result.stderr, result.stderr
