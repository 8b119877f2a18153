"""Pipelines: what each command does, taking typed requests; ``cli`` only parses and prints."""
