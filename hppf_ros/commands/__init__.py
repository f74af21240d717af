"""Subcommands of ``hppf``: one module each, every one exposing ``register(subparsers)``."""
