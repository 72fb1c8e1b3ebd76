"""The reports layer: result files, tables, CSV and figures. It renders records and
knows no solver.
"""

from .output import atomic_dir, dump_json
from .solution_files import (
    save_solution,
    solution_dict,
    stage_table,
    summary_markdown,
    summary_table,
)

__all__ = [
    "atomic_dir",
    "dump_json",
    "save_solution",
    "solution_dict",
    "stage_table",
    "summary_markdown",
    "summary_table",
]
