"""Shared fixtures."""

from __future__ import annotations

import os

# Small-matrix numpy work is faster single-threaded, and tests should not fight for cores.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
