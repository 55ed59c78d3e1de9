"""Subcommands of the ``chicken-traffic`` CLI, one module each, registered by :mod:`chicken_traffic.cli`."""
