"""The ``maglevctl`` command line: a thin layer over the library.

Commands are imported lazily so that ``maglevctl --help`` and ``maglevctl stage`` stay fast:
numba, scipy.signal, toppra and matplotlib load only in the commands that use them.
"""

from __future__ import annotations

import importlib

import click

from maglevctl import __version__

# command name -> (module, attribute, one-line help shown by `maglevctl --help`)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "stage": ("maglevctl.cli.stage_cmd", "stage", "Print the effective stage description as TOML."),
    "model": ("maglevctl.cli.model_cmd", "model", "Put the paper's figures beside the model's."),
    "check": ("maglevctl.cli.check_cmd", "check", "Parse, compile and check a motion program against every limit."),
    "compile": ("maglevctl.cli.compile_cmd", "compile", "Compile a motion program to a 5 kHz setpoint stream."),
    "run": ("maglevctl.cli.run_cmd", "run", "Run a program on the simulated stage; report tracking error and coil power."),
    "grid": ("maglevctl.cli.grid_cmd", "grid", "Lay out exposure sites on a wafer for a stepper recipe."),
    "sweep": ("maglevctl.cli.sweep_cmd", "sweep", "Run a program for many plants drawn from their tolerances."),
}


class LazyGroup(click.Group):
    def list_commands(self, ctx):
        return [name for name in COMMANDS if self._load(name) is not None]

    def get_command(self, ctx, name):
        return self._load(name)

    def format_commands(self, ctx, formatter):
        rows = [(name, COMMANDS[name][2]) for name in self.list_commands(ctx)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def invoke(self, ctx):
        """Run the command; what escapes it becomes one line and an exit status, never a traceback."""
        import errno
        import sys

        from maglevctl.cli.signals import Terminated, exit_status
        from maglevctl.io import OutputError
        from maglevctl.text import escape, fit_stream

        for stream in (sys.stdout, sys.stderr):  # µm as um where the terminal cannot show µ
            fit_stream(stream)
        try:
            return super().invoke(ctx)
        except (KeyboardInterrupt, Terminated) as exc:  # the finally blocks have cleaned up
            click.echo(f"\n{'interrupted' if isinstance(exc, KeyboardInterrupt) else 'terminated'}", err=True)
            sys.exit(exit_status(exc))
        except OutputError as exc:  # a full disk, a vanished folder, a closed FIFO
            click.echo(f"error: {exc}", err=True)
            sys.exit(1)
        except OSError as exc:
            if exc.errno == errno.EPIPE:  # click's own handling: a closed pipe is no error of ours
                raise
            where = f" ('{escape(str(exc.filename))}')" if exc.filename else ""
            click.echo(f"error: {escape(exc.strerror or str(exc))}{where}", err=True)
            sys.exit(1)

    @staticmethod
    def _load(name):
        if name not in COMMANDS:
            return None
        modname, attr, _ = COMMANDS[name]
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:  # the command is not part of this build
                return None
            raise
        return getattr(mod, attr)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="maglevctl")
def cli():
    """Motion programming, trajectory compilation and closed-loop simulation for the
    6-DOF maglev positioner of Kim & Hu (5.91 kg platen, 5 kHz lead-lag control).

    \b
    Examples:
      maglevctl check programs/wafer.prog
      maglevctl compile programs/circle.prog -o circle.npz
      maglevctl run programs/wafer.prog
      maglevctl model --json
      maglevctl grid --wafer 100mm --field 10mm --order fastest
    """


def main() -> None:
    from maglevctl.cli.signals import install

    install()
    cli(prog_name="maglevctl")
