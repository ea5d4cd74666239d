"""Virtual participants with planted, known truth (``hamp synth``, issue 3)."""
