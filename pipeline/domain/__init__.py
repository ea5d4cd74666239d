"""The toolkit's pure domain core: the paper's laws and words, each written once.

Every layer (analysis stages, planner, reports, evaluation, export) imports these instead of
spelling them out again. Pure NumPy and the standard library, no I/O, no imports from other
``pipeline`` packages.

- :mod:`.vocabulary`: tasks, scopes, the elements Φ, P, O and the eight primitive types.
- :mod:`.patterns`: HAMP strings (eq. 1): parse, format, merge, connection types (eq. 2).
- :mod:`.profiles`: cosine bell (eq. 11–12) and minimum jerk (eq. 13): progress, speed, cut
  fractions at k·peak, peak time; the planner's position, swivel and orientation profiles.
- :mod:`.laws`: Fitts' law (eq. 8), R_d (eq. 7), the R_Φ band lookup (Fig. 6, eq. 9–10).
- :mod:`.angles`: wrapping to (−π, π].
"""
