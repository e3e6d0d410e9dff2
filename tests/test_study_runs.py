"""How studies run: chunks, the run summaries' cache format, and the execution layer
(pool, Dask, errors; the cache has tests/test_cache.py)."""

import dataclasses
import json
from dataclasses import dataclass

import pytest

from fwmr_drake.app.cache import cache_key, key_digest
from fwmr_drake.app.execution import Execution
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping
from fwmr_drake.studies.alpha import AlphaStudy
from fwmr_drake.studies.gains import GainStudy
from fwmr_drake.studies.runs import (RunSummary, chunk_configs, part_summaries, part_tasks,
                                     run_study, simulate_many)

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


@dataclass(frozen=True)
class Fixed:
    """A study of given runs, returning their summaries."""

    runs: tuple
    name = "fixed"

    def configs(self):
        return list(self.runs)

    def assemble(self, summaries):
        return summaries


def _timeless(summaries):
    return [dataclasses.replace(s, wall_time=0.0, compute_per_step_median=None,
                                compute_per_step_p99=None) for s in summaries]


def test_chunks_are_deterministic_and_share_a_batch_key():
    configs = GainStudy(lambdas_eta=(1.0, 2.0, 3.0)).configs() + AlphaStudy().configs()
    chunks = chunk_configs(configs, size=16)
    assert chunks == chunk_configs(configs, size=16)
    assert sum(len(chunk.configs) for chunk in chunks) == len(configs)
    assert max(len(chunk.configs) for chunk in chunks) == 16
    assert cache_key(chunks[0]) == cache_key(chunk_configs(configs, size=16)[0])
    assert len({key_digest(cache_key(chunk)) for chunk in chunks}) == len(chunks)


def test_a_study_of_parts_chunks_each_part_on_its_own_and_keeps_each_order():
    parts = [AlphaStudy(alphas=(0.75, 1.0)).configs(),
             [case_config("case1", duration=2.0), case_config("case2", duration=2.0)]]
    tasks = part_tasks(parts)
    assert tasks == chunk_configs(parts[0]) + chunk_configs(parts[1])
    by_part = part_summaries(parts, LOCAL.map(tasks))
    assert [len(summaries) for summaries in by_part] == [2, 2]
    assert _timeless(by_part[1]) == _timeless(run_study(Fixed(tuple(parts[1])), LOCAL))


def test_process_pool_gives_the_local_results():
    study = Fixed(tuple(AlphaStudy(alphas=(0.75, 1.0)).configs()))   # two tasks
    serial = run_study(study, LOCAL)
    pooled = run_study(study, Execution(workers=2, cache_dir=None, progress=False))
    assert _timeless(pooled) == _timeless(serial)


def test_dask_cluster_gives_the_local_results():
    distributed = pytest.importorskip("distributed")
    small = GainStudy(lambdas_eta=(1.0, 3.0), lambdas_z=(2.0,))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = run_study(small, Execution(scheduler=cluster.scheduler_address,
                                            cache_dir=None, progress=False))
    local = run_study(small, LOCAL)
    for name in ("bound_T", "settling_eta", "tv_total"):
        assert getattr(remote, name).tolist() == getattr(local, name).tolist()


def test_a_run_summary_keeps_the_estimate_s_noise_through_the_cache_format():
    configs = [case_config("case1", duration=2.0,
                           controller=FiniteTimeBackstepping(
                               observer=observer)) for observer in
               ("none", "dob")]
    plain, observed = (RunSummary.of(r) for r in simulate_many(configs))
    assert plain.tail_std_d_hat is None and len(observed.tail_std_d_hat) == 3
    for summary in (plain, observed):
        assert RunSummary.from_data(json.loads(json.dumps(summary.to_data()))) == summary
    with pytest.raises(ValueError, match="wrong keys"):
        RunSummary.from_data({**plain.to_data(), "extra": 1.0})


def test_bad_execution_input_is_a_value_error():
    with pytest.raises(ValueError, match="workers"):
        Execution(workers=0)
