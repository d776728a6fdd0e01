"""Test-session set-up: the same fixed BLAS / OpenMP thread counts as the entry points
(:func:`repro.results.threads.pin_threads`), so solves in tests are repeatable."""

from repro.results.threads import pin_threads

pin_threads()
