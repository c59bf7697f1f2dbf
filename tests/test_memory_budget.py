"""The memory budget: under an address-space limit the API raises instead of aborting, and what needs
little memory still runs."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import LINUX

LIMIT = 2 << 30


MEMORY_CASES = {
    "task.sample": "cram.CatchingTask.paper().sample(np.zeros(40_000_000))",
    "arm.simulate": "cram.ElasticArm.paper().simulate(np.zeros(8), np.zeros((30_000_000, 2)), 1e-3)",
}


#: Inputs that once allocated gigabytes up front and now allocate nothing: they just run.
MEMORY_RUNS = {
    "env period": (
        "from cram.envs import ElasticArmCatchEnv as E\nenv = E(period=1e-6)\nenv.reset()\nenv.step([0, 1])"
    ),
}


def _limited(code: str) -> subprocess.CompletedProcess:
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))

    return subprocess.run(
        [sys.executable, "-c", f"import numpy as np, cram\n{code}"],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=limit,
    )


@pytest.mark.hardening
@pytest.mark.skipif(not LINUX, reason="RLIMIT_AS as Linux applies it")
@pytest.mark.parametrize("case", sorted(MEMORY_CASES))
def test_under_a_2_gib_address_space_limit_the_api_raises_instead_of_aborting(case):
    r = _limited(MEMORY_CASES[case])
    assert r.returncode not in (-signal.SIGABRT, 134), r.stderr[-2000:]
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(("MemoryError", "cram._cram.ConfigError", "ValueError")), last
    assert "budget" in last or "MemoryError" in last or "at most" in last, last


@pytest.mark.hardening
@pytest.mark.skipif(not LINUX, reason="RLIMIT_AS as Linux applies it")
@pytest.mark.parametrize("case", sorted(MEMORY_RUNS))
def test_under_a_2_gib_address_space_limit_what_needs_little_runs(case):
    r = _limited(MEMORY_RUNS[case])
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])


@pytest.mark.hardening
@pytest.mark.skipif(not LINUX, reason="RLIMIT_AS as Linux applies it")
def test_under_a_2_gib_address_space_limit_cram_run_refuses_huge_and_endless_files(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(600 << 20)  # sparse: no disk used
    for target in (big, Path("/dev/zero")):
        code = f"import sys; from cram import cli; sys.exit(cli.main(['run', {str(target)!r}]))"
        r = _limited(code)
        assert r.returncode == 2, (target, r.returncode, r.stderr[-2000:])
        assert r.stderr.count("\n") == 1 and "longer than" in r.stderr, r.stderr
