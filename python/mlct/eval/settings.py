"""The setting every benchmark table is measured at, in one place.

They are the shipped model's defaults (manifest.controls: NFE 2, omega 4, 4 s), fixed here rather
than read from whichever export is installed so that the tables of different models stay
comparable. tests/python/test_eval_settings.py holds them to the shipped manifest.
"""

BENCH_NFE = 2
BENCH_OMEGA = 4.0
BENCH_SECONDS = 4.0
