"""Where the read-only shared samples live: ``../shared/data`` beside the project.

Tests read them in place and skip with a message naming the path when they are absent.
"""

from pathlib import Path

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
