"""Start the build's worker without running the user's script a second time.

A spawned process imports the parent's ``__main__`` again before it runs its target (that is how
it finds functions defined there). A user's script that calls ``build_static_map`` at its top
level, without ``if __name__ == "__main__":``, then runs its build again inside the worker: the
worker dies during its start, and the parent, still writing the worker's arguments into the
start pipe (more than the pipe holds), waits forever. The worker's target and arguments live in
staticmap's own modules, so the worker does not need the script: while it starts, the main
module is shown without its file and spec, and the worker skips it. Where the arguments do refer
to ``__main__`` (a reader class defined in the script), the script is imported as usual and the
guard is the user's, as Python's multiprocessing documentation asks.
"""

from __future__ import annotations

import pickle
import sys
from collections.abc import Iterator
from contextlib import contextmanager


def refers_to_main(arguments: tuple) -> bool:
    """Whether pickling ``arguments`` names something defined in the main script (``__main__``,
    or ``__mp_main__`` in a process that was itself spawned from a script)."""
    try:
        pickled = pickle.dumps(arguments, protocol=pickle.HIGHEST_PROTOCOL)
    except (TypeError, AttributeError, pickle.PicklingError):
        return True  # the start itself will say what cannot be sent
    return b"__main__" in pickled or b"__mp_main__" in pickled


@contextmanager
def main_script_hidden(arguments: tuple) -> Iterator[None]:
    """While a process is spawned inside this block, it does not import the main script
    (unless ``arguments`` need it)."""
    main = sys.modules.get("__main__")
    hidden = {}
    if main is not None and not refers_to_main(arguments):
        for name in ("__file__", "__spec__"):
            if getattr(main, name, None) is not None:
                hidden[name] = getattr(main, name)
                setattr(main, name, None)
    try:
        yield
    finally:
        for name, value in hidden.items():
            setattr(main, name, value)
