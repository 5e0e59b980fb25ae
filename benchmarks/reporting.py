"""What the benchmarks write: a run's results files, and the generated blocks of the docs
(the text between a benchmark's two markers, rewritten from its committed results by its
``--write-docs``)."""

import json
from pathlib import Path


def write_results(out, lines, results):
    """``out``.txt (the report's lines) and ``out``.json (``results``), its folder made."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".txt").write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps(results, indent=1) + "\n")
    print(f"written {out}.txt, .json")


def replace_block(doc, begin, end, text):
    """Write ``text`` between the lines ``begin`` and ``end`` of the file ``doc``."""
    doc = Path(doc)
    head, rest = doc.read_text().split(begin)
    _, tail = rest.split(end)
    doc.write_text(head + begin + "\n" + text + "\n" + end + tail)
