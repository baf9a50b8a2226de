"""One-line errors for click commands and groups, also when they run on their own.

The main ``artmouth`` group turns user errors into one ``error: ...`` line and exit
code 2. Commands defined in the sub-packages use these classes so that the same
contract holds when they are invoked directly (tests, scripts): click's usage
errors and :class:`~artmouth.errors.ArtmouthError` both become one line.
"""

from __future__ import annotations

import click

from artmouth.errors import ArtmouthError


def short_help(cmd: click.Command, limit: int = 45) -> str:
    """A command's one-line help: its first paragraph, cut at a word near ``limit`` characters.

    click's own rule stops at the first period, which cuts "(fig. 20)" or "eq. 27" in half.
    """
    if cmd.short_help:
        return cmd.short_help
    first = " ".join((cmd.help or "").strip().split("\n\n")[0].split())
    if len(first) <= limit:
        return first.rstrip(".")
    cut = first[: limit - 3].rsplit(" ", 1)[0]
    return cut.rstrip(",;:(") + "..."


class CommandList:
    """Mixin for groups: the command list shows each command's first paragraph (see :func:`short_help`)."""

    def format_commands(self, ctx, formatter):
        rows = []
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is None or cmd.hidden:
                continue
            rows.append((name, short_help(cmd, formatter.width - 6 - max(len(n) for n in self.list_commands(ctx)))))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


def fail(message: str, code: int = 2):
    """Print ``error: message`` (on one line) to stderr and exit with ``code``."""
    line = " ".join(str(message).split()) or "failed"
    click.echo(f"error: {line}", err=True)
    raise click.exceptions.Exit(code)


class _OneLine:
    """Mixin: usage errors, ArtmouthErrors and ClickExceptions become one ``error:`` line."""

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as e:
            fail(e.format_message())

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except ArtmouthError as e:
            fail(str(e), e.exit_code)
        except click.ClickException as e:
            fail(e.format_message())


class OneLineCommand(_OneLine, click.Command):
    """A command whose user errors are one ``error:`` line."""


class OneLineGroup(CommandList, _OneLine, click.Group):
    """A group with the same contract; its sub-commands are :class:`OneLineCommand`."""

    command_class = OneLineCommand

    def resolve_command(self, ctx, args):
        try:
            return super().resolve_command(ctx, args)
        except click.UsageError as e:
            fail(e.format_message())


OneLineGroup.group_class = OneLineGroup
