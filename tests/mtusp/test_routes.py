"""The route graph's DP against brute force over every choice of nodes."""

import itertools
import math

import numpy as np
import pytest

import mtusp
from mtusp.planner import prepare


@pytest.fixture(scope="module")
def instance():
    area = mtusp.random_area((10, 10), 0.25, seed=2)
    rr, cc = np.nonzero(area.free)
    starts = [area.cell_center(rr[0], cc[0]), area.cell_center(rr[-1], cc[-1])]
    return prepare(area, [tuple(map(float, s)) for s in starts], 2.5)


def _brute(inst, vehicle, seq, finish):
    D = inst.oracle.D
    best = math.inf
    for choice in itertools.product(*[inst.cand.set_nodes[x] for x in seq]):
        path = [inst.start_nodes[vehicle], *choice] + ([finish] if finish is not None else [])
        best = min(best, sum(float(D[a, b]) for a, b in zip(path, path[1:])))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_route_cost_equals_brute_force(instance, seed):
    rng = np.random.default_rng(seed)
    m = len(instance.cover)
    seq = [int(x) for x in rng.choice(m, size=min(4, m), replace=False)]
    rg = instance.route_graph
    for v in (0, 1):
        assert rg.cost(v, seq) == pytest.approx(_brute(instance, v, seq, None), rel=1e-6)
        state = rg.build(v, seq)
        assert state.cost == pytest.approx(rg.cost(v, seq), rel=1e-6)
        nodes = rg.choose(v, seq)
        D = instance.oracle.D
        path = [instance.start_nodes[v], *nodes]
        assert sum(float(D[a, b]) for a, b in zip(path, path[1:])) == pytest.approx(state.cost, rel=1e-6)
        assert all(n in instance.cand.set_nodes[x] for n, x in zip(nodes, seq))


@pytest.mark.parametrize("seed", range(8))
def test_splice_equals_the_cost_of_the_spliced_route(instance, seed):
    rng = np.random.default_rng(100 + seed)
    m = len(instance.cover)
    seq = [int(x) for x in rng.choice(m, size=min(6, m), replace=False)]
    rest = [x for x in range(m) if x not in seq]
    rg = instance.route_graph
    state = rg.build(0, seq)
    L = len(seq)
    a = int(rng.integers(1, L + 2))
    b = int(rng.integers(a, L + 2))
    chain = [int(x) for x in rng.choice(rest, size=2, replace=False)]
    spliced = seq[: a - 1] + chain + seq[b - 1:]
    assert rg.splice(state, a, b, chain) == pytest.approx(rg.cost(0, spliced), rel=1e-6)


def test_fixed_finish_counts_the_way_back(instance):
    area = instance.area
    inst = prepare(area, [tuple(map(float, area.cell_center(*np.argwhere(area.free)[0])))], 2.5, finish="start")
    seq = list(range(min(3, len(inst.cover))))
    assert inst.route_graph.cost(0, seq) == pytest.approx(_brute(inst, 0, seq, inst.start_nodes[0]), rel=1e-6)
