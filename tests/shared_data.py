"""Where the read-only shared samples live: ``../shared/data`` beside the project.

Tests read them in place and skip with a message naming the path when they are absent.
``HAMP_SHARED_DATA`` overrides the location (the mutation run copies the tests elsewhere).
"""

import os
from pathlib import Path

SHARED_DATA = Path(os.environ.get("HAMP_SHARED_DATA")
                   or Path(__file__).resolve().parents[2] / "shared" / "data")
