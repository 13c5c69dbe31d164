"""Spec §9: each robot's random stream is its own. A planner gets a ``numpy.random.Generator``;
nothing in it (its ``SeedSequence``: entropy and spawn key) may give away the scenario's seed or
let the planner rebuild the other robot's stream, which would let a chaser replay the target's
planner and foresee its moves."""

from __future__ import annotations

import numpy as np
import pytest

from planner_core import parse_scenario, scenarios
from planner_core.simulation import loop


def _generators(seed: int, monkeypatch: pytest.MonkeyPatch) -> dict[str, np.random.Generator]:
    """The generators the run hands the target's and the chaser's planners."""
    got: dict[str, np.random.Generator] = {}
    real = loop.make_planner

    def spy(settings, step, start, goal, rng, **more):  # type: ignore[no-untyped-def]
        got["chaser" if more.get("chaser") else "target"] = rng
        return real(settings, step, start, goal, rng, **more)

    monkeypatch.setattr(loop, "make_planner", spy)
    doc = scenarios.get("paper")
    doc["seed"], doc["max_iterations"] = seed, 1
    loop.run(parse_scenario(doc))
    return got


def _draws(rng: np.random.Generator) -> np.ndarray:
    return rng.random(16)


def _rebuilds(seq: np.random.SeedSequence) -> list[np.random.SeedSequence]:
    """Every stream a planner could derive from its own SeedSequence without the seed."""
    ent = seq.entropy
    out = [np.random.SeedSequence(ent), *np.random.SeedSequence(ent).spawn(4)]
    out += [np.random.SeedSequence(ent, spawn_key=(i,)) for i in range(4)]
    out += [np.random.SeedSequence(ent, spawn_key=(*seq.spawn_key, i)) for i in range(4)]
    out += seq.spawn(4)
    return out


@pytest.mark.parametrize("seed", [0, 1, 12345])
def test_neither_robot_can_rebuild_the_others_stream(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    gens = _generators(seed, monkeypatch)
    seqs = {who: g.bit_generator.seed_seq for who, g in gens.items()}
    fresh = {who: _draws(np.random.default_rng(s)) for who, s in seqs.items()}
    for who, other in (("chaser", "target"), ("target", "chaser")):
        seq = seqs[who]
        assert isinstance(seq, np.random.SeedSequence)
        # the seed is not in what the robot holds ...
        words = np.atleast_1d(np.asarray(seq.entropy, dtype=object)).tolist()
        assert seed not in words and not np.array_equal(seq.entropy, seed) and tuple(seq.spawn_key) == ()
        # ... and nothing it can derive from it is the other robot's stream
        for derived in _rebuilds(seq):
            assert not np.array_equal(_draws(np.random.default_rng(derived)), fresh[other])
        # the scenario seed's own derivations are not either robot's stream
        for derived in _rebuilds(np.random.SeedSequence(seed)):
            assert not np.array_equal(_draws(np.random.default_rng(derived)), fresh[who])
    assert not np.array_equal(fresh["chaser"], fresh["target"])


def test_the_streams_are_the_seeds_and_differ_between_seeds(monkeypatch: pytest.MonkeyPatch) -> None:
    a = {w: _draws(np.random.default_rng(g.bit_generator.seed_seq)) for w, g in _generators(7, monkeypatch).items()}
    b = {w: _draws(np.random.default_rng(g.bit_generator.seed_seq)) for w, g in _generators(7, monkeypatch).items()}
    c = {w: _draws(np.random.default_rng(g.bit_generator.seed_seq)) for w, g in _generators(8, monkeypatch).items()}
    for who in ("target", "chaser"):
        np.testing.assert_array_equal(a[who], b[who])
        assert not np.array_equal(a[who], c[who])
