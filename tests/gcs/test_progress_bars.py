"""The transfer progress bars: a redraw per item on a terminal is fine, into a log file it is not."""

from gcs.commands.transfer import Bars


def test_bars_into_a_file_write_a_few_lines_and_end_on_the_total(capsys):
    bars = Bars()
    for done in range(1001):
        bars("upload mission", done, 1000)
    for done in range(11):
        bars("verify mission", done, 10)
    bars.close()
    err = capsys.readouterr().err
    draws = err.replace("\r", "\n").splitlines()
    assert len([d for d in draws if d.strip()]) < 20  # not one per item
    assert "upload mission" in err and "1000/1000" in err  # the last state is always drawn
    assert "10/10" in err


def test_disabled_bars_write_nothing(capsys):
    bars = Bars(enabled=False)
    bars("upload mission", 5, 10)
    bars.close()
    assert capsys.readouterr().err == ""
