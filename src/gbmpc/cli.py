"""Command-line interface (placeholder, filled below)."""


def main(argv=None) -> int:
    return 0
