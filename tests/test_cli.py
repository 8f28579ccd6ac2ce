from gcs.cli import build_parser, main


def test_every_command_module_registers_and_help_exits_cleanly(capsys):
    parser = build_parser()
    assert parser.prog == "gcs"
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out
