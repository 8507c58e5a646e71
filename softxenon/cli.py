"""The ``softxenon`` command line.

Each sub-command lives in its own module, which provides ``configure(parser)`` and
``run(args) -> int``; modules are imported only when their command runs, so that
``softxenon info`` does not pay for numba and ``softxenon view`` does not need moderngl.

User errors (:class:`softxenon.errors.SoftxenonError`) become one line on stderr and exit
status 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from softxenon.raster.target import ISAS, IsaError, choose_target

# command name -> (module, one-line help)
COMMANDS = {
    "view": ("softxenon.viewer.app", "open the interactive viewer (the default command)"),
    "render": ("softxenon.commands.render", "render a scene or OBJ headless to a PNG"),
    "serve": ("softxenon.serve.command", "the viewer in a web browser, for machines with no display"),
    "reference": ("softxenon.gl.command", "render the same scene through real OpenGL (Mesa)"),
    "compare": ("softxenon.compare", "compare two images: PSNR, error shares, diff heat-map"),
    "info": ("softxenon.info", "print what an OBJ file holds"),
    "stages": ("softxenon.stages", "write one image per pipeline stage, with an HTML page"),
    "inspect": ("softxenon.commands.inspect", "the history of one pixel: every fragment, the winner's terms"),
    "bench": ("softxenon.bench", "benchmark the CPU pipeline against OpenGL on llvmpipe"),
}


def _error(message: str) -> int:
    print(f"softxenon: error: {message}", file=sys.stderr)
    return 2


class _Parser(argparse.ArgumentParser):
    """A usage mistake (an unknown option, a missing value) is one line on stderr and exit
    status 2, like every other user error; ``--help`` still prints the full usage."""

    def error(self, message):
        print(f"softxenon: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


# the commands that compile kernels, and so take --isa
COMPILING = ("view", "serve", "render", "stages", "bench", "inspect")


def _isa_from(argv: list[str]) -> str | None:
    """The value of ``--isa`` anywhere in argv: it must reach the environment before
    numba is imported, which building the parser already does."""
    for i, a in enumerate(argv):
        if a == "--isa" and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith("--isa="):
            return a.split("=", 1)[1]
    return None


def version() -> str:
    """The installed distribution's version; a checkout that is not installed: __version__."""
    from importlib.metadata import PackageNotFoundError, version as dist_version

    try:
        return dist_version("softxenon")
    except PackageNotFoundError:
        from softxenon import __version__
        return __version__


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="softxenon",
        description="A CPU software rasterizer re-implementing the Xenon Render OpenGL renderer.",
    )
    parser.add_argument(
        "--no-jit",
        action="store_true",
        help="run the pipeline as plain Python (slow; for stepping through it in a debugger)",
    )
    parser.add_argument("--version", action="version", version=f"softxenon {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module_name)
        if name in COMPILING:
            p.add_argument("--isa", choices=ISAS, default=None,
                           help="compile the kernels for this ISA (default: native; avx2 on an "
                                "AVX-512 machine measures what most machines run); or SOFTXENON_ISA")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name and module_name.startswith(exc.name):
                p.set_defaults(_missing=True)
                continue
            raise
        module.configure(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # --no-jit must take effect before numba is imported anywhere.
    if "--no-jit" in argv:
        os.environ["NUMBA_DISABLE_JIT"] = "1"
    isa = _isa_from(argv)
    if isa is not None:
        os.environ["SOFTXENON_ISA"] = isa
        try:
            choose_target(dict(os.environ))
        except IsaError as exc:
            return _error(str(exc).replace("SOFTXENON_ISA=", "--isa ").replace("SOFTXENON_ISA", "--isa"))
    known = set(COMMANDS) | {"-h", "--help", "--version"}
    if not any(a in known for a in argv):
        argv.insert(len([a for a in argv if a == "--no-jit"]), "view")
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_missing", False):
        return _error(f"the '{args.command}' command is not available in this build yet")
    from softxenon.errors import SoftxenonError

    module = importlib.import_module(args._module)
    try:
        return int(module.run(args) or 0)
    except SoftxenonError as exc:
        return _error(str(exc))
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
