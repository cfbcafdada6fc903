"""Answers the solver is checked against, written independently of it and used only
by the tests (imported as ``oracles.<name>``: tests/ is on sys.path under pytest)."""
