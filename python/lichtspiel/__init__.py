"""lichtspiel: scientific visualization through the RenderMan Interface.

The package has two faces: a RenderMan-compliant renderer written in Rust
(RIB reader and writer so far) and a Python pipeline that turns simulation
snapshots into scenes and movies. RIB is the seam between them.

Examples
--------
>>> import lichtspiel
>>> isinstance(lichtspiel.__version__, str)
True
"""

import os

from lichtspiel._core import __version__
from lichtspiel.errors import LichtspielError, RibError

__all__ = ["LichtspielError", "RibError", "__version__", "include_dir"]


def include_dir() -> str:
    """The folder of ``ri.h``, the C header that ``Procedural "DynamicLoad"``
    plugins are built with (``cc -shared -fPIC -I "$DIR" ...``).

    Examples
    --------
    >>> import os, lichtspiel
    >>> os.path.isfile(os.path.join(lichtspiel.include_dir(), "ri.h"))
    True
    """
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "include")
