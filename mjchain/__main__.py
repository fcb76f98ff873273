"""``python -m mjchain``: the command line, without the working folder on ``sys.path``.

``python -m`` puts the working folder first on ``sys.path`` (unless ``-P`` or
``PYTHONSAFEPATH``); that entry is removed here, before the command runs, so that no module
lying in the working folder (a ``payload.py`` beside a downloaded scenario) can be imported by
its name. mjchain never adds the working folder to ``sys.path`` itself (docs/controllers.md,
"What a scenario file can make mjchain do").
"""

import os
import sys


def _drop_working_folder() -> None:
    """Remove the entry ``python -m`` put first on ``sys.path``: the working folder."""
    if sys.flags.safe_path or not sys.path:
        return
    first = sys.path[0]
    try:
        here = first == "" or os.path.samefile(first, os.getcwd())
    except OSError:
        here = False
    if here:
        del sys.path[0]


_drop_working_folder()

from .cli import main  # noqa: E402  (after the working folder is off sys.path)

sys.exit(main())
