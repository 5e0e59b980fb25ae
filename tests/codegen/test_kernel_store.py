"""The store of compiled kernels (ltdmodel.codegen.library.KERNEL_STORE): a template's
kernel is the same C in every train (named by a hash of it, its group's index table by
block), so a new train made of templates compiled before compiles only its dispatch file
and the kernels it adds, with the values of a build from nothing, bit for bit."""

import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
from ltdmodel.components.train.train import Train
from test_fused import assert_identical, evaluate, points

import ltdmodel as ltd
from ltdmodel.codegen import fused, library

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")


def consist(wagons):
    """Two locomotives and ``wagons`` C80 wagons between them (wedge gears)."""
    return Train.from_types(["HXD1"] + ["C80"] * wagons + ["HXD1", "C80", "TAIL"], v0=10.0,
                            params={"reduction": 170e3})


def kernel_files(model):
    """The kernel files of ``model``'s fused program (its dispatch file left out)."""
    fp = library.fused_program(model)
    return {name for name, kind in fp.kinds.items() if kind != "dispatch"}


def compiled_since(n):
    """The files gcc compiled since ``library.stats["gcc"]`` had ``n`` rows."""
    return {row[0] for row in library.stats["gcc"][n:]}


@pytest.mark.slow
def test_a_new_train_of_known_templates_compiles_only_its_dispatch_file(tmp_path,
                                                                        codegen_cache):
    small, large = ltd.compile(consist(3)), ltd.compile(consist(9))
    shared = kernel_files(small) & kernel_files(large)
    assert len(shared) >= 4, "the two trains should share most templates' kernels"
    store = tmp_path / "libs"
    n = len(library.stats["gcc"])
    library.grouped_library_functions(small, directory=store)
    first = compiled_since(n)
    assert kernel_files(small) <= first  # nothing was stored yet
    assert {p.name.rsplit("_", 1)[0] + ".c" for p in (store / library.KERNEL_STORE)
            .glob("*.o")} == kernel_files(small)
    n = len(library.stats["gcc"])
    warm = library.grouped_library_functions(large, directory=store)
    again = compiled_since(n)
    dispatch = {f for f in again if f.endswith("_fused.c")}
    assert len(dispatch) == 1
    assert again - dispatch == kernel_files(large) - kernel_files(small)
    # the same library as one built from nothing
    fresh = library.grouped_library_functions(large, directory=tmp_path / "fresh")
    for t, xs, z in points(large):
        assert_identical(evaluate(*warm, large, t, xs, z), evaluate(*fresh, large, t, xs, z))


@pytest.mark.slow
def test_a_damaged_stored_kernel_is_compiled_again(tmp_path, codegen_cache):
    model = ltd.compile(consist(3))
    store = tmp_path / "libs"
    ref = library.grouped_library_functions(model, directory=store)
    for obj in (store / library.KERNEL_STORE).glob("*.o"):
        obj.write_bytes(b"not an object file")
    other = ltd.compile(consist(4))  # its own library: the damaged kernels linked first
    n = len(library.stats["gcc"])
    f, why = library.grouped_dae_function(other, directory=store)
    assert f is not None and "fused program" in why
    assert kernel_files(other) & kernel_files(model) <= compiled_since(n)
    assert all(Path(p).read_bytes()[:4] == b"\x7fELF"
               for p in (store / library.KERNEL_STORE).glob("*.o"))
    again = library.grouped_library_functions(model, directory=tmp_path / "fresh")
    for t, xs, z in points(model):
        assert_identical(evaluate(*again, model, t, xs, z), evaluate(*ref, model, t, xs, z))


def test_a_kernel_has_the_same_c_whatever_its_group_size():
    """The residual kernels read W through the block's index table at offsets j * BLOCK:
    no group size in their C (it was j * lanes), so their names (hashes of the C) agree."""
    small, large = ltd.compile(consist(3)), ltd.compile(consist(9))
    sizes = {g.name: g.n for g in small.grouped.groups}
    grown = [g.name for g in large.grouped.groups if sizes.get(g.name, g.n) != g.n]
    assert grown, "a group should have more instances in the larger train"
    assert kernel_files(small) == kernel_files(large)
    gather = np.arange(2 * 3 * fused.BLOCK).reshape(2, 3 * fused.BLOCK)
    table = fused.block_major(gather)
    # block b, input j, lane c at b * 2 * BLOCK + j * BLOCK + c
    b, j, c = 2, 1, 5
    assert table[b * 2 * fused.BLOCK + j * fused.BLOCK + c] == gather[j, b * fused.BLOCK + c]


@pytest.mark.slow
def test_kernels_compiled_ahead_from_a_small_train_are_the_trains(tmp_path, monkeypatch,
                                                                   codegen_cache):
    """ahead.start compiles a small train's kernels into the store in the background; the
    larger train's build takes them from there (waiting for one being compiled) and
    compiles the rest, its values those of a build from nothing, bit for bit."""
    from ltdmodel.codegen import ahead

    small, large = ltd.compile(consist(3)), ltd.compile(consist(9))
    store = tmp_path / "libs"
    assert ahead.store_is_empty(store)
    queued = ahead.start(small, directory=store)
    assert queued == len(kernel_files(small))
    n = len(library.stats["gcc"])
    built = library.grouped_library_functions(large, directory=store)
    rows = library.stats["gcc"][n:]
    done_ahead = {r[0].split(" ")[0] for r in rows if r[0].endswith("(ahead)")}
    compiled = {r[0] for r in rows if not r[0].endswith("(ahead)")}
    assert done_ahead, "the thread compiled none of them"
    assert done_ahead.isdisjoint(compiled)  # no kernel compiled twice
    assert done_ahead | compiled >= kernel_files(large)
    assert not ahead.store_is_empty(store)
    fresh = library.grouped_library_functions(large, directory=tmp_path / "fresh")
    for t, xs, z in points(large):
        assert_identical(evaluate(*built, large, t, xs, z), evaluate(*fresh, large, t, xs, z))


def test_kernels_written_for_other_flags_than_the_probes_are_not_compiled(tmp_path,
                                                                          monkeypatch):
    """Written before the probe's choice is known, a small train's kernels are compiled
    ahead only if the probe chose the flags they were written for."""
    from ltdmodel.codegen import ahead, kernels

    monkeypatch.setattr(kernels, "likely_vector_flags",
                        lambda compiler="gcc": (("-DLTD_VM_exp",), ("-lm",)))
    store = tmp_path / "libs"
    compiled = []  # what the thread compiled (an exception there would not fail the test)
    monkeypatch.setattr(library, "store_compiled", lambda *a, **kw: compiled.append(a))
    assert ahead.start(ltd.compile(consist(3)), directory=store) > 0
    for thread in [t for t in threading.enumerate() if t.name == "ltdmodel-ahead"]:
        thread.join()
    assert compiled == [] and ahead.store_is_empty(store)
