"""The benchmarks' Markdown tables (columns padded to their widest cell)."""

from __future__ import annotations


def print_table(head: tuple, rows: list[tuple]) -> None:
    """Print ``rows`` under ``head`` as a Markdown table."""
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows, strict=True)]
    fmt = "| " + " | ".join(f"{{:<{w}}}" for w in widths) + " |"
    print(fmt.format(*head))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(fmt.format(*r))
