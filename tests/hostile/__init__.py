"""Hostile input: mutated decks and damaged files must fail with exit 2 and a message, never a traceback."""
