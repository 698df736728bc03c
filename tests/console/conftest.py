"""Shared helpers of the console's tests (console_harness.py: a stand-in Facility, the app served in
a thread, the real ``dualdome console`` as a subprocess)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
