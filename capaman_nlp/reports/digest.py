"""The digest of a ``solution.json``: a SHA-256 of its content, written into it.

An export or a replay runs the plan that ``solution.json`` describes, so a file edited by
hand after it was written must not pass for the solver's result. The digest is taken over
the file's own data (every key but ``digest``, as strict JSON with sorted keys and no
spaces), so the check needs no other file of the folder. It detects edits, not forgery:
anyone can recompute it.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from .output import finite_or_none

KEY = "digest"


def content_digest(data: dict[str, Any]) -> str:
    """``sha256:<hex>`` of ``data`` without its ``digest`` key, in canonical strict JSON."""
    body = finite_or_none({k: v for k, v in data.items() if k != KEY})
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def with_digest(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with its ``digest`` as the last key."""
    return {**{k: v for k, v in data.items() if k != KEY}, KEY: content_digest(data)}
