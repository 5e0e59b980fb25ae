"""The generated blocks of the docs: the text between a benchmark's two markers, rewritten
from its committed results (each benchmark's ``--write-docs``)."""

from pathlib import Path


def replace_block(doc, begin, end, text):
    """Write ``text`` between the lines ``begin`` and ``end`` of the file ``doc``."""
    doc = Path(doc)
    head, rest = doc.read_text().split(begin)
    _, tail = rest.split(end)
    doc.write_text(head + begin + "\n" + text + "\n" + end + tail)
