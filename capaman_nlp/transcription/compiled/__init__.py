"""Compiled per-node derivatives: the node's physics as C, built once and cached.

The per-node function y(alpha, alpha', alpha'', p) = (tau_i alpha_i' [W], tau [N m],
s [m], reach [-]) depends on the crank states and the machine only, so one compiled
library serves every trajectory size: the NLP chains it to the control points through
the constant B-spline basis (in MX), and each node's Jacobian keeps the true sparsity.
CasADi generates C for the function and its derivatives, the system C compiler builds a
shared library (in the background on a first run, which uses the interpreted graph
meanwhile), cached under ``$CAPAMAN_NLP_CACHE`` (default ``~/.cache/capaman_nlp``). Without
a compiler, or when compiling fails, the interpreted graph is used and one warning says
so. ``CAPAMAN_NLP_COMPILE=0`` turns compiling off.

One concept a module, in the order a first run goes through them:

- :mod:`.loading`: :func:`compiled_node_function`, what a run calls (the library, or None),
  and :func:`loaded_node_function`, the library only if the cache already has it;
- :mod:`.index`: the library's name (a hash of its C and the flags) and the index that
  finds it without generating C;
- :mod:`.checksums`: a library's record (size, SHA-256), checked before it is loaded;
- :mod:`.validation`: whether a library may be loaded (one without a record is tried in a
  child process) and the removal of a damaged one;
- :mod:`.background`: the detached build of a first run and its marker;
- :mod:`.builder`: :func:`build_library` (``python -m capaman_nlp compile``): build,
  record and install a library;
- :mod:`.codegen`: the per-node function and the C CasADi generates for it;
- :mod:`.compiler`: the C compiler's flags and its call (process groups, killed with the build);
- :mod:`.cache`: the cache folder processes share (its lock, private temporary files,
  the cleanup after dead builders);
- :mod:`.messages`: :class:`CompileWarning`, once per cause, errors in one line;
- :mod:`.mapping`: :func:`compiled_map`, the function over the NLP's nodes.

The names below are the public face (the NLP's build, the CLI's ``compile``, ``inspect``);
the rest is reached through its module.
"""

from .builder import build_library
from .index import library_path
from .loading import compiled_node_function, loaded_node_function
from .mapping import compiled_map
from .messages import CompileWarning

__all__ = [
    "CompileWarning",
    "build_library",
    "compiled_map",
    "compiled_node_function",
    "library_path",
    "loaded_node_function",
]
