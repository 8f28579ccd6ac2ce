from pathlib import Path

import pytest

from gcs.cli import build_parser, main


def test_without_a_command_the_usage_is_shown(capsys):
    parser = build_parser()
    assert parser.prog == "gcs"
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


COMMANDS = sorted(build_parser()._subparsers._group_actions[0].choices)  # type: ignore[union-attr]


def test_the_commands_the_readme_shows_are_all_there():
    for name in ("sitl", "plan", "export", "upload", "download", "clear", "plan-and-upload", "fly", "demo"):
        assert name in COMMANDS


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_that_exits_cleanly(command, capsys):
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: gcs {command}") and len(out.splitlines()) > 3


def test_demo_on_arduplane_without_a_binary_says_so(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("GCS_ARDUPLANE", raising=False)
    assert main(["demo", "--arduplane", "--out-dir", str(tmp_path)]) != 0
    assert "No ArduPlane SITL binary given: pass its path or set GCS_ARDUPLANE." in capsys.readouterr().err
    assert main(["demo", "--arduplane", str(tmp_path / "nope"), "--out-dir", str(tmp_path)]) != 0
    assert "is not an executable file" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_a_time_limit_that_is_not_a_positive_number_is_refused(tmp_path, capsys, value):
    with pytest.raises(SystemExit):
        main(["plan", "any.toml", "--out", str(tmp_path / "p.json"), "--time-limit", value])
    said = capsys.readouterr().err
    assert f"argument --time-limit: {value} must be a finite number of seconds above 0" in said


def test_plan_writes_both_files_or_neither(tmp_path, capsys):
    out = tmp_path / "p.json"
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "thesis_fig4_1.toml"
    code = main(["plan", str(scenario), "--out", str(out), "--plot", str(blocked / "p.png"),
                 "--time-limit", "2", "--quiet"])
    assert code != 0 and not out.exists() and list(tmp_path.iterdir()) == [blocked]
    assert f"cannot write {blocked / 'p.png'}: the folder {blocked} does not exist" in capsys.readouterr().err
