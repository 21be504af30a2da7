"""Scenes: scenario files (YAML, built-ins) and one perception step over them."""
