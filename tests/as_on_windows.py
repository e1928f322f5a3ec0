"""Runs a Python module the way Windows would meet it: `python tests/as_on_windows.py -m gateway ARGS`.

Windows has no `resource`, `fcntl`, `termios` or `pty`, and its event loop has no signal handlers.
Here, for the gateway's own code (any module whose name starts with `gateway`), importing one of
those raises ModuleNotFoundError, whether or not another library imported it first; and every
event loop's `add_signal_handler` / `remove_signal_handler` raise NotImplementedError, as
Windows' do. Third-party libraries keep their POSIX imports: on Windows they take their own
Windows paths (pyserial's serialwin32, ...), which this machine cannot run.

    python tests/as_on_windows.py -m gateway --source sim ...    run the module as __main__
    python tests/as_on_windows.py --import-all gateway           import every module of the package;
                                                                 one line per failure, status 1 if any
"""

from __future__ import annotations

import asyncio
import builtins
import pkgutil
import runpy
import sys
import traceback

WINDOWS_LACKS = frozenset({"resource", "fcntl", "termios", "pty", "tty", "grp", "pwd", "posix"})
OWN_CODE = "gateway"

_real_import = builtins.__import__


def _import(name, globals=None, locals=None, fromlist=(), level=0):
    importer = (globals or {}).get("__name__", "") or ""
    if level == 0 and name.split(".")[0] in WINDOWS_LACKS and (importer == OWN_CODE or
                                                               importer.startswith(OWN_CODE + ".")):
        raise ModuleNotFoundError(f"No module named {name!r} (as on Windows)", name=name)
    return _real_import(name, globals, locals, fromlist, level)


def _no_signal_handlers(self, *args, **kwargs):
    raise NotImplementedError  # what Windows' ProactorEventLoop and SelectorEventLoop raise


def as_on_windows() -> None:
    builtins.__import__ = _import
    for loop_class in {type(asyncio.new_event_loop()), asyncio.SelectorEventLoop, asyncio.BaseEventLoop}:
        loop_class.add_signal_handler = _no_signal_handlers
        loop_class.remove_signal_handler = _no_signal_handlers


def import_all(package: str) -> int:
    failures = 0
    root = __import__(package)
    for info in pkgutil.walk_packages(root.__path__, package + "."):
        if info.name.endswith(".__main__"):  # (importing it runs the command)
            continue
        try:
            __import__(info.name)
        except Exception as exc:  # noqa: BLE001 - each failure is reported, one line each
            failures += 1
            where = traceback.extract_tb(exc.__traceback__)[-1]
            print(f"{info.name}: {type(exc).__name__}: {exc} ({where.filename}:{where.lineno})")
    print(f"imported {package} and its modules: {failures} failed")
    return 1 if failures else 0


def main() -> int:
    as_on_windows()
    args = sys.argv[1:]
    if args[:1] == ["--import-all"] and len(args) == 2:
        return import_all(args[1])
    if args[:1] == ["-m"] and len(args) >= 2:
        sys.argv = [args[1], *args[2:]]
        runpy.run_module(args[1], run_name="__main__", alter_sys=True)
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
