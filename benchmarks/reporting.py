"""What the benchmarks write: a run's results files, and the generated blocks of the docs
(the text between a benchmark's two markers, rewritten from its committed results by its
``--write-docs``); and the tree of an earlier commit that a before/after benchmark runs."""

import json
import subprocess
import tarfile
from pathlib import Path

ROOT = Path(__file__).parents[1]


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


def base_tree(commit, folder):
    """The files of ``commit`` under ``folder``/base (git archive of this repository): the
    code a before/after benchmark runs as "before"."""
    archive = Path(folder) / "base.tar"
    subprocess.run(["git", "archive", "-o", str(archive), commit], cwd=ROOT, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(Path(folder) / "base", filter="data")
    return Path(folder) / "base"
