"""Learner checkpoints: bitwise resume, deterministic and atomic files, damaged, foreign, future and
tampered files refused cleanly, crafted files fuzzed within bounded memory."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import cram
from conftest import (
    assert_defined_metrics,
    assert_same_results,
    blowing_up,
    call_cleanly,
    in_threads,
    outcome,
    paper_learner,
    short_config,
)
from cram.results import LOG_FIELDS
from filecraft import crc32c, frame_checkpoint, read_checkpoint_json


def rigid_learner() -> cram.Learner:
    return cram.Learner(cram.RigidArm.paper(), cram.CatchingTask.paper(), cram.RigidNeuroadaptive())


@pytest.fixture(scope="module")
def checkpoint_bytes(tmp_path_factory) -> bytes:
    learner = paper_learner("E")
    learner.run(trials=1)
    path = tmp_path_factory.mktemp("ckpt") / "learner.ckpt"
    learner.save(path)
    return path.read_bytes()


def _load(tmp_path, data: bytes) -> cram.Learner:
    path = tmp_path / "damaged.ckpt"
    path.write_bytes(data)
    return cram.Learner.load(path)


@pytest.fixture(scope="module")
def small_checkpoint(tmp_path_factory) -> Path:
    learner = short_config(trials=2).learner()
    learner.run(trials=2)
    path = tmp_path_factory.mktemp("ckpt") / "small.ckpt"
    learner.save(path)
    return path


def tampered(tmp_path: Path, source: Path, edit) -> Path:
    doc = read_checkpoint_json(source.read_bytes())
    edit(doc)
    out = tmp_path / "tampered.ckpt"
    out.write_bytes(frame_checkpoint(doc))
    return out


def neuro(doc):
    return doc["state"]["Elastic"]["Neuroadaptive"]


def history_bits(history: list[dict]) -> list[dict]:
    bits = lambda v: np.float64(v).tobytes() if isinstance(v, float) else v  # noqa: E731
    return [{k: bits(v) for k, v in m.items()} for m in history]


TESTS = Path(__file__).parent


#: Peak resident memory the fuzzing child may reach (it starts at ~100 MB with NumPy and
#: Hypothesis). The budget lets a single object reach 4 GiB of address space, but reserved
#: storage is not touched, so a crafted file that is accepted stays far below this.
PEAK_RSS_BYTES = 1 << 30


CHILD = r"""
import json, resource, sys, tempfile
from pathlib import Path

sys.path.insert(0, {tests!r})
import numpy as np
from hypothesis import HealthCheck, example, given, settings, strategies as st

import cram
from filecraft import frame_checkpoint, network_file, read_checkpoint_json

EXAMPLES = {examples}
work = Path(tempfile.mkdtemp())
outcomes = {{"loaded": 0, "refused": 0}}


def load(loader, data, use):
    path = work / "f"
    path.write_bytes(data)
    try:
        obj = loader(path)
    except ValueError as e:  # CheckpointError and ConfigError are ValueErrors
        assert str(e), "an error without a message"
        outcomes["refused"] += 1
        return
    # Loaded: it must work.
    use(obj)
    outcomes["loaded"] += 1


EXTREME = st.sampled_from([0, 1, 2, 3, 25, 255, 256, 65535, 65536, 65537, 2**31 - 1, 2**32 - 2,
                           2**32 - 1, 2**32, 2**40, 2**63 - 1, 2**64 - 1])
SIZE = st.one_of(EXTREME, st.integers(0, 64))
FLOAT = st.one_of(st.sampled_from([0.0, -1.0, 1e-300, 1e300, float("inf"), float("nan"), 0.1, 1.0]),
                  st.floats(-10, 10))


def use_network(net):
    c = net.config()
    if c["index_dim"] <= 64 and c["state_dim"] <= 64:
        net.predict(np.zeros(c["index_dim"]), np.zeros(c["state_dim"]))
    net.stored_cells, net.weight_norm


@settings(max_examples=EXAMPLES, derandomize=True, database=None, deadline=None,
          suppress_health_check=list(HealthCheck))
@given(
    layers=SIZE, index_dim=SIZE, state_dim=SIZE, outputs=SIZE,
    n_sizes=st.integers(0, 8), size=FLOAT, offsets=st.integers(0, 3), basis=st.integers(0, 4),
    sigma=FLOAT, max_cells=SIZE, reserve_cells=SIZE,
    cells=st.integers(0, 6), layer=SIZE, coord=st.integers(-2**63, 2**63 - 1), weight=FLOAT,
    declared=st.dictionaries(st.sampled_from(["cell_sizes", "cell_layers", "coords", "weights", "centres"]),
                             EXTREME, max_size=2),
    plausible=st.booleans(),
)
@example(layers=25, index_dim=2, state_dim=2, outputs=10**6, n_sizes=2, size=1.0, offsets=0, basis=0,
         sigma=0.1, max_cells=2**20, reserve_cells=4096, cells=0, layer=0, coord=0, weight=0.0,
         declared={{}}, plausible=True)  # an empty network whose reserve alone asks for 32 GB
def fuzz_network(layers, index_dim, state_dim, outputs, n_sizes, size, offsets, basis, sigma,
                 max_cells, reserve_cells, cells, layer, coord, weight, declared, plausible):
    if plausible:
        # Sizes consistent with each other but one or two of them extreme: such a file decodes
        # as far as the memory the sizes imply together.
        n_sizes = index_dim = max(n_sizes, 1)
        size, sigma, offsets, basis, declared = 1.0, 0.1, offsets % 2, basis % 3, {{}}
        layers, cells, coord = max(layers % 70_000, 1), min(cells, 2), coord % 1000
        reserve_cells = min(reserve_cells, max_cells)
    data = network_file(
        layers=layers, index_dim=index_dim, state_dim=state_dim, outputs=outputs,
        cell_sizes=[size] * n_sizes, offsets=offsets, basis=basis, sigma=sigma,
        max_cells=max_cells, reserve_cells=reserve_cells,
        cell_layers=[layer % 3] * cells, coords=[coord] * (cells * min(index_dim, 8)),
        weights=[weight] * (cells * min(outputs, 8)), centres=[weight] * (cells * min(state_dim, 8)),
        declared=declared,
    )
    load(cram.Cram.load, data, use_network)


base_learner = cram.ExperimentConfig.paper("E", trials=1, trajectory={{"hold_time": 0.1}}).learner()
base_learner.run(trials=1)
base_learner.save(work / "base.ckpt")
BASE = read_checkpoint_json((work / "base.ckpt").read_bytes())
NEURO = ("state", "Elastic", "Neuroadaptive")
# Places to edit, as paths into the checkpoint's JSON.
PATHS = [
    ("config", "trials"), ("config", "trial", "substeps"), ("config", "trial", "period"),
    ("config", "controller", "beta"), ("config", "controller", "networks", 0, "layers"),
    ("config", "controller", "networks", 1, "max_cells"),
    ("config", "controller", "networks", 2, "reserve_cells"),
    ("config", "controller", "networks", 0, "cell_theta"),
    NEURO + ("config", "beta"), NEURO + ("config", "networks", 0, "layers"),
    NEURO + ("networks", 0, "config", "layers"), NEURO + ("networks", 0, "config", "outputs"),
    NEURO + ("networks", 1, "config", "index_dim"), NEURO + ("networks", 1, "config", "state_dim"),
    NEURO + ("networks", 2, "config", "max_cells"), NEURO + ("networks", 2, "config", "reserve_cells"),
    NEURO + ("networks", 0, "layers"), NEURO + ("networks", 0, "coords"), NEURO + ("networks", 1, "weights"),
    NEURO + ("networks", 2, "centres"), NEURO + ("sites", "gamma1", "cells"),
    NEURO + ("sites", "gamma2", "basis"),
    NEURO + ("previous", "theta_dot"), NEURO + ("previous", "valid"), ("history",), ("history", 0, "steps"),
]
JSON_FLOAT = FLOAT.filter(lambda x: x == x and abs(x) != float("inf"))  # JSON has no nan
VALUE = st.one_of(SIZE, JSON_FLOAT, st.booleans(), st.none(), st.lists(SIZE, max_size=30),
                  st.lists(JSON_FLOAT, max_size=30), st.text(max_size=5))


def edit(doc, path, value):
    for key in path[:-1]:
        doc = doc[key]
    doc[path[-1]] = value


def use_learner(learner):
    learner.config(), learner.history()
    learner.run_trial()


@settings(max_examples=EXAMPLES, derandomize=True, database=None, deadline=None,
          suppress_health_check=list(HealthCheck))
@given(edits=st.lists(st.tuples(st.sampled_from(PATHS), VALUE), min_size=1, max_size=3))
@example(edits=[(NEURO + ("networks", 0, "config", "outputs"), 10**6)])
@example(edits=[(NEURO + ("networks", 0, "config", "outputs"), 10**6)]
         + [(NEURO + ("networks", 0, key), []) for key in ("layers", "coords", "weights", "centres")])
@example(edits=[(NEURO + ("networks", 2, "config", "state_dim"), 2**31)])
@example(edits=[(("config", "controller", "networks", 1, "max_cells"), 2**32 - 2)])
@example(edits=[(NEURO + ("config", "beta"), 5.0)])
def fuzz_checkpoint(edits):
    doc = json.loads(json.dumps(BASE))
    for path, value in edits:
        edit(doc, path, value)
    load(cram.Learner.load, frame_checkpoint(doc), use_learner)


fuzz_network()
fuzz_checkpoint()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux
print("outcomes", outcomes["loaded"], outcomes["refused"], "peak", peak, flush=True)
"""


@pytest.mark.hardening
@pytest.mark.parametrize(
    "make, k",
    [
        (lambda: paper_learner("E"), 2),
        (lambda: paper_learner("C"), 1),
        (lambda: paper_learner("E", networks=[{"offsets": "asymmetric", "cell_theta": 0.4}] * 3), 1),
        (rigid_learner, 2),
    ],
    ids=["scheme-E", "scheme-C", "scheme-E-asymmetric", "rigid"],
)
def test_resume_is_bitwise_identical(tmp_path, make, k):
    reference = make().run(trials=k + 3, keep=[k + 3])

    first = make()
    first.run(trials=k, keep=[])
    ckpt = tmp_path / "learner.ckpt"
    first.save(ckpt)

    resumed = cram.Learner.load(ckpt)
    assert resumed.trials_run == k
    assert resumed.config() == first.config()
    assert resumed.history() == first.history()
    assert resumed.stored_cells == first.stored_cells
    assert resumed.weight_norm == first.weight_norm

    result = resumed.run(trials=3, keep=[k + 3])
    assert result.trials == k + 3
    assert_same_results(result, reference)  # trials 1..k from the checkpoint, k+1..k+3 run again
    for f in LOG_FIELDS:
        assert np.array_equal(result.trial(k + 3).arrays[f], reference.trial(k + 3).arrays[f]), f
    # the learner that saved is not disturbed by saving
    assert_same_results(first.run(trials=3), reference)


@pytest.mark.hardening
def test_checkpoint_bytes_are_deterministic(tmp_path):
    learner = paper_learner("E")
    learner.run(trials=1)
    learner.save(tmp_path / "a.ckpt")
    learner.save(tmp_path / "b.ckpt")
    cram.Learner.load(tmp_path / "a.ckpt").save(tmp_path / "c.ckpt")
    a = (tmp_path / "a.ckpt").read_bytes()
    assert a == (tmp_path / "b.ckpt").read_bytes() == (tmp_path / "c.ckpt").read_bytes()
    assert a[:8] == b"CRAMLRN\0"


@pytest.mark.hardening
def test_save_is_atomic(tmp_path):
    learner = paper_learner("E")
    learner.run(trials=1)
    ckpt = tmp_path / "learner.ckpt"
    learner.save(ckpt)
    old = ckpt.read_bytes()
    assert os.listdir(tmp_path) == ["learner.ckpt"]  # no temporary file left

    learner.run(trials=1)
    with pytest.raises(OSError):
        learner.save(tmp_path / "no-such-dir" / "learner.ckpt")
    assert ckpt.read_bytes() == old
    assert os.listdir(tmp_path) == ["learner.ckpt"]

    # a target that cannot be replaced (a non-empty directory): the rename fails, the temp goes
    blocked = tmp_path / "blocked"
    blocked.mkdir()
    (blocked / "x").write_text("x")
    with pytest.raises(OSError):
        learner.save(blocked)
    assert sorted(os.listdir(tmp_path)) == ["blocked", "learner.ckpt"]
    assert os.listdir(blocked) == ["x"]
    assert cram.Learner.load(ckpt).trials_run == 1

    # overwriting replaces the whole file
    learner.save(ckpt)
    assert cram.Learner.load(ckpt).trials_run == 2
    assert sorted(os.listdir(tmp_path)) == ["blocked", "learner.ckpt"]


@pytest.mark.hardening
@pytest.mark.parametrize("keep", [12, 19, 20, 100, 0.5, -8, -1])
def test_truncated_checkpoint_raises(tmp_path, checkpoint_bytes, keep):
    data = checkpoint_bytes
    n = int(len(data) * keep) if isinstance(keep, float) else (len(data) + keep if keep < 0 else keep)
    with pytest.raises(cram.CheckpointError, match="truncated") as info:
        _load(tmp_path, data[:n])
    assert isinstance(info.value, ValueError)


@pytest.mark.hardening
@pytest.mark.parametrize("keep", [0, 3, 7])
def test_checkpoint_shorter_than_the_magic_raises(tmp_path, checkpoint_bytes, keep):
    with pytest.raises(cram.CheckpointError):
        _load(tmp_path, checkpoint_bytes[:keep])


@pytest.mark.hardening
@pytest.mark.parametrize("where", [0.25, 0.5, 0.75, -9, -1])
def test_corrupted_checkpoint_raises(tmp_path, checkpoint_bytes, where):
    data = bytearray(checkpoint_bytes)
    i = len(data) + where if isinstance(where, int) else int(len(data) * where)
    data[i] ^= 0x01
    with pytest.raises(cram.CheckpointError, match="corrupt|checksum"):
        _load(tmp_path, bytes(data))


@pytest.mark.hardening
def test_future_version_checkpoint_raises(tmp_path, checkpoint_bytes):
    data = checkpoint_bytes
    assert struct.unpack("<I", data[8:12])[0] >= 1
    with pytest.raises(cram.CheckpointError, match=r"version 99") as info:
        _load(tmp_path, data[:8] + struct.pack("<I", 99) + data[12:])
    assert "not supported" in str(info.value) or "supported" in str(info.value)


@pytest.mark.hardening
def test_foreign_file_raises(tmp_path, checkpoint_bytes):
    with pytest.raises(cram.CheckpointError, match="magic"):
        _load(tmp_path, b"PK\x03\x04" + checkpoint_bytes[4:])
    net = cram.Cram(6, 4, 2, [3, 3, 0.2, 0.2, 1, 1])
    net.save(tmp_path / "net.cram")
    with pytest.raises(cram.CheckpointError, match="magic|not a"):
        cram.Learner.load(tmp_path / "net.cram")
    with pytest.raises(OSError):
        cram.Learner.load(tmp_path / "missing.ckpt")


@pytest.mark.hardening
def test_corrupted_payload_with_valid_checksum_never_panics(tmp_path, checkpoint_bytes):
    """A payload damaged *and* re-checksummed (a buggy writer, not bit rot) either fails to load
    with a CheckpointError or loads a learner that runs a trial without panicking."""
    data = checkpoint_bytes
    (length,) = struct.unpack("<Q", data[12:20])
    payload = data[20 : 20 + length]
    assert struct.unpack("<I", data[8:12])[0] == 2 and crc32c(b"123456789") == 0xE3069283
    assert crc32c(payload) == struct.unpack("<I", data[-4:])[0]
    rng = np.random.default_rng(11)
    loaded = 0
    for _ in range(40):
        damaged = bytearray(payload)
        damaged[int(rng.integers(len(damaged)))] ^= int(rng.integers(1, 256))
        framed = data[:20] + bytes(damaged) + struct.pack("<I", crc32c(bytes(damaged)))
        learner, exc = call_cleanly(_load, tmp_path, framed, allowed=(cram.CheckpointError,))
        if exc is not None:
            continue
        loaded += 1
        result, exc = call_cleanly(learner.run, trials=1, allowed=(cram.CramError,))
        if result is not None:
            assert_defined_metrics(result)
    # most damage is caught by decoding and validation (measured 288 of 300)
    assert loaded < 20


@pytest.mark.hardening
def test_checkpoint_after_divergence_loads(tmp_path):
    """BUG repro: the checkpoint of a learner whose trial diverged (metrics or weights inf/NaN)
    saves, but does not load: "payload does not decode: invalid type: null, expected f64"."""
    learner = paper_learner("E", nu=1e200)
    learner.run(trials=1)
    learner.save(tmp_path / "diverged.ckpt")
    resumed = cram.Learner.load(tmp_path / "diverged.ckpt")
    assert resumed.trials_run == 1
    assert resumed.history()[0]["status"] == "diverged"


@pytest.mark.hardening
def test_concurrent_saves_to_one_path(tmp_path):
    """BUG repro: two threads saving checkpoints to the same path collide on the temporary file
    (its name is `.{name}.tmp-{pid}`, the same for every thread), so saves fail with
    "No such file or directory" and a half-written file can be renamed into place."""
    learners = [paper_learner("E"), rigid_learner()]
    for k, learner in enumerate(learners):
        learner.run(trials=k + 1)
    target = tmp_path / "shared.ckpt"
    errors: list[BaseException] = []

    def save(learner):
        for _ in range(30):
            try:
                learner.save(target)
            except BaseException as exc:
                errors.append(exc)

    in_threads(save, [(lr,) for lr in learners])
    assert cram.Learner.load(target).trials_run in (1, 2)
    assert os.listdir(tmp_path) == ["shared.ckpt"]
    assert not errors, f"{len(errors)} of 60 saves failed, e.g. {errors[0]!r}"


@pytest.mark.hardening
@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: neuro(d)["config"].__setitem__("beta", 7.0), "beta"),
        (lambda d: neuro(d)["config"]["g1"].__setitem__(0, 9.0), "g1"),
        (lambda d: neuro(d)["networks"][0]["config"].__setitem__("layers", 7), "layers"),
        (lambda d: neuro(d)["networks"][1]["config"].__setitem__("sigma", 0.5), "sigma"),
        (lambda d: neuro(d)["networks"][2]["config"].__setitem__("outputs", 10**6), "outputs"),
        (lambda d: neuro(d)["sites"]["gamma1"].__setitem__("cells", [10**9] * 3), None),
    ],
    ids=["gain", "gain-vector", "network-layers", "network-sigma", "network-outputs-huge", "sites"],
)
def test_checkpoint_state_is_checked_against_its_config(tmp_path, small_checkpoint, edit, field):
    """Was: a checkpoint whose stored controller disagreed with its config loaded, and ran with
    other gains than `config()` reports, or aborted on the sizes it asked for."""
    # The crafting round-trips: only the edit makes the file bad.
    untouched = cram.Learner.load(tampered(tmp_path, small_checkpoint, lambda doc: None))
    assert untouched.trials_run == 2
    assert untouched.run_trial()[0] == cram.Learner.load(small_checkpoint).run_trial()[0]
    path = tampered(tmp_path, small_checkpoint, edit)
    code = f"""
        learner = cram.Learner.load({str(path)!r})
        learner.run_trial()
        print("loaded", learner.config()["controller"]["beta"])
    """
    result = outcome(code)
    if field is None:  # derived data: rebuilt, so the file loads and runs
        assert result == "OK", result
    else:
        assert result.startswith("RAISED ValueError CheckpointError"), result
        assert field in result, result


@pytest.mark.hardening
def test_a_checkpoint_with_non_finite_history_loads_bit_for_bit(tmp_path):
    # The torque's square overflows: rms_torque = inf; diverged before the hold: hold metrics NaN.
    learner = blowing_up("motor_pd", 1e80).learner()
    learner.run(1)
    history = learner.history()
    assert history[0]["rms_torque"] == np.inf and np.isnan(history[0]["residual_vibration"])
    learner.save(tmp_path / "ck.cram")
    loaded = cram.Learner.load(tmp_path / "ck.cram")
    assert history_bits(loaded.history()) == history_bits(history)
    loaded.save(tmp_path / "again.cram")
    assert (tmp_path / "again.cram").read_bytes() == (tmp_path / "ck.cram").read_bytes()


@pytest.mark.fuzz
@pytest.mark.skipif(sys.platform != "linux", reason="ru_maxrss units and abort codes are Linux's")
def test_crafted_files_load_or_fail_cleanly_within_bounded_memory():
    script = textwrap.dedent(CHILD).format(tests=str(TESTS), examples=300)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"rc={proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    assert "panic" not in proc.stderr.lower(), proc.stderr[-4000:]
    words = proc.stdout.split()
    i = words.index("outcomes")
    loaded, refused, peak = int(words[i + 1]), int(words[i + 2]), int(words[i + 4])
    # Both outcomes happen (the fuzzing is not all refusals), and memory stayed bounded.
    assert loaded > 0 and refused > 0, proc.stdout
    assert peak < PEAK_RSS_BYTES, f"peak RSS {peak / 2**20:.0f} MiB"
    print(f"loaded {loaded}, refused {refused}, peak RSS {peak / 2**20:.0f} MiB")
