"""Commands and groups invoked on their own keep the CLI's contract: a user error is one ``error:`` line.

Also the command lists of ``--help``: each command's first paragraph, cut at a word, on one line.
"""

from __future__ import annotations

import click
import pytest
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.commands.campaign import campaign
from artmouth.commands.files import inspect_command
from artmouth.commands.oneline import OneLineCommand, OneLineGroup, fail, short_help
from artmouth.errors import ArtmouthError

#: click's own message (its wording changes between versions), here on one line after "error: "
NO_SUCH_OPTION = click.NoSuchOption("--bogus").format_message()


class Busy(ArtmouthError):
    exit_code = 3


def _one_error_line(r, code: int = 2) -> str:
    """The one stderr line of a failed invocation (asserting there is exactly one, and nothing else)."""
    assert r.exit_code == code, (r.exit_code, r.output, r.exception)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert "Usage:" not in r.output and "Traceback" not in r.output and r.stdout == ""
    return lines[0]


def _demo():
    @click.group(cls=OneLineGroup)
    def demo():
        """Demonstration group."""

    @demo.command()
    @click.option("--count", type=int, default=1)
    def fit(count):
        """Fit the model (fig. 20) to the data, eq. 27, with every point weighted by its uncertainty.

        A second paragraph that never shows in a command list.
        """
        click.echo(f"fitted {count}")

    @demo.command(hidden=True)
    def secret():
        """Not listed."""

    @demo.command()
    @click.argument("what")
    def explode(what):
        """Raise what is asked."""
        if what == "user":
            raise Busy("the rig is busy:\n  try again   later")
        if what == "click":
            raise click.FileError("x.yaml", hint="unreadable")
        if what == "empty":
            fail("   ")
        raise RuntimeError("a bug")

    @demo.group()
    def sub():
        """A nested group."""

    @sub.command()
    def leaf():
        """A leaf."""

    return demo


@pytest.mark.parametrize("help_text,limit,expected", [
    ("Fit the model (fig. 20) to the data.\n\nMore.", 45, "Fit the model (fig. 20) to the data"),  # not cut at "fig."
    ("One\n   two\n three.", 45, "One two three"),  # whitespace of the docstring collapsed
    ("Compare the thresholds of several runs, with their uncertainties.", 45,
     "Compare the thresholds of several runs..."),  # cut at a word, the comma dropped
    ("Maps (with bars)", 10, "Maps..."),  # "(" left at the cut is dropped too
    (None, 45, ""),
])
def test_short_help_is_the_first_paragraph_cut_at_a_word(help_text, limit, expected):
    got = short_help(click.Command("c", help=help_text), limit)
    assert got == expected and len(got) <= limit


def test_an_explicit_short_help_wins():
    assert short_help(click.Command("c", help="Long help.", short_help="short")) == "short"


def test_command_list_shows_each_first_paragraph_on_one_line_and_hides_hidden():
    demo = _demo()
    r = CliRunner().invoke(demo, ["--help"], terminal_width=80)
    assert r.exit_code == 0, r.output
    listed = r.output.split("Commands:\n")[1].splitlines()
    assert [ln.split()[0] for ln in listed] == ["explode", "fit", "sub"]  # not the hidden one
    fit_line = next(ln for ln in listed if ln.split()[0] == "fit")
    assert "Fit the model (fig. 20) to the data, eq. 27" in fit_line and fit_line.endswith("...")
    assert len(fit_line) <= 78
    r = CliRunner().invoke(campaign, ["--help"], terminal_width=80)  # a real group run on its own
    listed = r.output.split("Commands:\n")[1].splitlines()
    assert [ln.split()[0] for ln in listed] == sorted(campaign.commands)  # every sub-command, in order
    report_line = next(ln for ln in listed if ln.split()[0] == "report")
    assert report_line.split(None, 1)[1] == short_help(campaign.commands["report"], 78 - 6 - len("validate"))


def test_a_bad_option_of_a_command_on_its_own_is_one_error_line_exit_2(tmp_path):
    line = _one_error_line(CliRunner().invoke(inspect_command, ["--bogus", str(tmp_path)]))
    assert line == f"error: {NO_SUCH_OPTION}"
    line = _one_error_line(CliRunner().invoke(inspect_command, []))
    assert line == "error: Missing argument 'RUN.mcap'."
    line = _one_error_line(CliRunner().invoke(inspect_command, [str(tmp_path / "none.mcap")]))
    assert str(tmp_path / "none.mcap") in line  # the command's own ArtmouthError, named on one line


def test_errors_in_a_command_body_are_one_line_with_their_exit_code():
    demo = _demo()
    assert _one_error_line(CliRunner().invoke(demo, ["explode", "user"]), 3) == \
        "error: the rig is busy: try again later"  # the ArtmouthError's own exit code, on one line
    assert _one_error_line(CliRunner().invoke(demo, ["explode", "click"])) == \
        "error: Could not open file 'x.yaml': unreadable"
    assert _one_error_line(CliRunner().invoke(demo, ["explode", "empty"])) == "error: failed"
    r = CliRunner().invoke(demo, ["explode", "bug"])  # not a user error: a bug keeps its exception
    assert r.exit_code == 1 and isinstance(r.exception, RuntimeError) and "error:" not in r.stderr


def test_group_errors_are_one_line_at_every_level():
    demo = _demo()
    assert _one_error_line(CliRunner().invoke(demo, ["nope"])) == "error: No such command 'nope'."
    assert _one_error_line(CliRunner().invoke(demo, ["fit", "--count", "many"])) == \
        "error: Invalid value for '--count': 'many' is not a valid integer."
    assert _one_error_line(CliRunner().invoke(demo, ["sub", "nope"])) == "error: No such command 'nope'."
    assert type(demo.commands["sub"]) is OneLineGroup and type(demo.commands["fit"]) is OneLineCommand
    r = CliRunner().invoke(demo, ["fit", "--count", "2"])
    assert r.exit_code == 0 and r.stdout == "fitted 2\n" and r.stderr == ""
    # the real campaign group on its own, and under the artmouth program
    assert _one_error_line(CliRunner().invoke(campaign, ["nope"])) == "error: No such command 'nope'."
    assert _one_error_line(CliRunner().invoke(main, ["campaign", "report", "--bogus", "d"])) == \
        f"error: {NO_SUCH_OPTION}"
