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
