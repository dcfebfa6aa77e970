"""Network shape, fitness, GA / CMA-ES reproducibility, weights artifact."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from b2p2_core.climbing.artifact import default_weights_path, load_weights, save_weights
from b2p2_core.climbing.network import N_WEIGHTS, NetworkSpec, forward
from b2p2_core.climbing.training import Evaluator, roulette_reproduction, train
from b2p2_core.stairs import parse_stair_spec


def test_network_has_15_weights_no_bias_and_a_clipped_output():
    assert N_WEIGHTS == 15
    spec = NetworkSpec()
    w = np.ones(15)
    # no bias: zero normalised inputs give zero output
    assert forward(w, np.array([spec.d_ref]), np.array([0.0]))[0] == 0.0
    big = forward(np.full(15, 1.0), np.array([0.8]), np.array([1.0]))
    assert big[0] == pytest.approx(np.pi / 2)
    neg = np.ones(15)
    neg[10:] = -1.0  # output weights negated: the lower saturation, the chassis line by default
    assert spec.out_min == 0.0
    assert forward(neg, np.array([0.8]), np.array([1.0]))[0] == 0.0
    # nose-down pitch is fed as level (beta_min 0): the same command as at beta = 0
    wr = np.random.default_rng(1).uniform(-1, 1, 15)
    d = np.array([0.2, 0.5, 0.8])
    assert np.array_equal(forward(wr, d, np.full(3, -0.2)), forward(wr, d, np.zeros(3)))
    assert not np.array_equal(forward(wr, d, np.full(3, 0.2)), forward(wr, d, np.zeros(3)))
    thesis = NetworkSpec(out_min=-np.pi / 2, beta_min=-np.inf)  # the thesis's network
    assert not np.array_equal(forward(wr, d, np.full(3, -0.2), thesis), forward(wr, d, np.zeros(3), thesis))
    assert forward(neg, np.array([0.8]), np.array([1.0]), thesis)[0] == pytest.approx(-np.pi / 2)
    assert forward(np.full(15, 1.0), np.array([0.8]), np.array([1.0]), thesis)[0] == pytest.approx(np.pi / 2)
    with pytest.raises(ValueError):
        forward(np.ones(14), np.array([0.3]), np.array([0.0]))
    # a batch: one weight row per robot
    out = forward(np.random.default_rng(0).uniform(-1, 1, (7, 15)), np.full(7, 0.3), np.zeros(7))
    assert out.shape == (7,)


def test_roulette_takes_every_gene_from_a_fit_individual():
    rng = np.random.default_rng(0)
    pop = np.arange(40, dtype=float).reshape(4, 10)
    f = np.array([0.0, 0.0, 0.0, 10.0])  # shifted: individual 3 owns almost the whole wheel
    new = roulette_reproduction(pop, f, rng)
    assert new.shape == pop.shape
    assert np.array_equal(new, np.tile(pop[3], (4, 1)))


#: a validation set of two short stairs where the model selection is not what a test is about
#: (the default one, 24 stairs of up to 10 steps, is most of a small training's time)
SMALL_VALIDATION = (parse_stair_spec("2x0.12x0.30"), parse_stair_spec("1x0.18x0.25"))


@pytest.mark.parametrize("method", ["ga", "cmaes"])
def test_training_is_reproducible_with_a_seed(method):
    small = (parse_stair_spec("2x0.10x0.30"),)
    a = train(method, Evaluator(stairs=small, validation=SMALL_VALIDATION), seed=3, generations=2, popsize=8)
    b = train(method, Evaluator(stairs=small, validation=SMALL_VALIDATION), seed=3, generations=2, popsize=8)
    c = train(method, Evaluator(stairs=small, validation=SMALL_VALIDATION), seed=4, generations=2, popsize=8)
    assert np.array_equal(a.weights, b.weights) and a.best_fitness == b.best_fitness
    assert not np.array_equal(a.weights, c.weights)
    assert a.evaluations == 16 and len(a.history.rows) == 2


def test_weights_artifact_round_trip_and_the_shipped_artifact(tmp_path):
    w = np.linspace(-1, 1, 15)
    p = save_weights(tmp_path / "w.yaml", w, NetworkSpec(), "t", "1", {"method": "test"})
    w2, spec, doc = load_weights(p)
    assert np.array_equal(w, w2) and spec == NetworkSpec() and doc["provenance"]["method"] == "test"
    # an artifact written before out_min / beta_min existed keeps the thesis's network
    old = yaml.safe_load(p.read_text())
    del old["network"]["out_min"], old["network"]["beta_min"]
    (tmp_path / "old.yaml").write_text(yaml.safe_dump(old))
    old_spec = load_weights(tmp_path / "old.yaml")[1]
    assert old_spec.out_min == pytest.approx(-np.pi / 2) and old_spec.beta_min == -np.inf
    (tmp_path / "bad.yaml").write_text("format: b2p2_climber_weights/1\nweights: [1, 2]\n")
    with pytest.raises(ValueError):
        load_weights(tmp_path / "bad.yaml")
    shipped = default_weights_path()
    ws, _, doc = load_weights(shipped)
    assert ws.shape == (15,) and doc["provenance"]["method"] in ("ga", "cmaes")


@pytest.mark.parametrize("method", ["ga", "cmaes"])
def test_two_worker_processes_give_the_same_training_as_in_process(method):
    small = (parse_stair_spec("2x0.10x0.30"), parse_stair_spec("1x0.15x0.30"))
    one = train(method, Evaluator(stairs=small, validation=SMALL_VALIDATION), seed=5, generations=2, popsize=12,
                workers=1)
    ev = Evaluator(stairs=small, validation=SMALL_VALIDATION)
    two = train(method, ev, seed=5, generations=2, popsize=12, workers=2)
    assert one.workers == 1 and two.workers == 2
    assert np.array_equal(one.weights, two.weights) and one.best_fitness == two.best_fitness
    assert [r[:6] for r in one.history.rows] == [r[:6] for r in two.history.rows]
    assert ev.worker_cpu > 0.0 and ev._workers is None  # the worker did simulate, and is gone


def test_workers_are_stopped_when_training_fails():
    import multiprocessing

    small = (parse_stair_spec("2x0.10x0.30"),)

    def boom(gen, hist):
        raise KeyboardInterrupt  # as a Ctrl-C between generations

    before = {p.pid for p in multiprocessing.active_children()}
    with pytest.raises(KeyboardInterrupt):
        train("ga", Evaluator(stairs=small), seed=1, generations=3, popsize=8, callback=boom, workers=2)
    left = [p for p in multiprocessing.active_children() if p.pid not in before]
    assert left == []
    with pytest.raises(ValueError):
        train("ga", Evaluator(stairs=small), seed=1, generations=1, popsize=4, workers=0)


def test_validation_picks_the_generation_best_that_climbs_most_validation_stairs():
    short = (parse_stair_spec("2x0.15x0.28"),)
    val = (parse_stair_spec("2x0.12x0.30"), parse_stair_spec("2x0.18x0.25"), parse_stair_spec("3x0.10x0.22"))
    plain = train("ga", Evaluator(stairs=short, validation=()), seed=4, generations=4, popsize=16, workers=1)
    ev = Evaluator(stairs=short, validation=val)
    chosen = train("ga", ev, seed=4, generations=4, popsize=16, workers=1)
    assert plain.validation_success is None and plain.validation_candidates == 0 and plain.fitness == plain.best_fitness
    assert chosen.best_fitness == plain.best_fitness and chosen.fitness <= chosen.best_fitness
    assert [r[:6] for r in chosen.history.rows] == [r[:6] for r in plain.history.rows]  # the search is unchanged
    assert 1 <= chosen.validation_candidates <= 4 and 0.0 <= chosen.validation_success <= 1.0
    # the returned individual climbs as many validation stairs as the best-fitness one, or more
    rate = ev.validate(np.stack([chosen.weights, plain.weights]))
    assert rate[0] == chosen.validation_success and rate[0] >= rate[1]


def test_the_descent_network_is_the_hand_posture_plus_a_learnt_correction():
    from b2p2_core.climbing.network import DESCENT_NETWORK, DESCENT_THETA, descent_hand_policy, forward

    d, b = np.array([0.8, 0.3, 0.8]), np.array([0.0, -0.4, 0.3])
    zero = forward(np.zeros(15), d, b, DESCENT_NETWORK)
    np.testing.assert_array_equal(zero, descent_hand_policy(d, b, b))
    assert zero[0] == DESCENT_THETA
    w = np.zeros(15)
    w[1], w[10] = 1.0, 1.0  # one hidden neuron on the signed inclination
    out = forward(w, d, b, DESCENT_NETWORK)
    assert out[1] < DESCENT_THETA < out[2]  # nose-down is seen (no floor on beta)
    assert forward(np.full(15, -1.0), d, b, DESCENT_NETWORK).min() >= -np.pi / 2


def test_descent_training_runs_down_the_stairs_and_two_workers_agree():
    from b2p2_core.climbing.network import DESCENT_NETWORK
    from b2p2_core.climbing.training import DESCENT_SIM

    small = (parse_stair_spec("2x0.15x0.30"), parse_stair_spec("1x0.20x0.30"))

    def evaluator():
        return Evaluator(stairs=small, validation=SMALL_VALIDATION, descend=True, net=DESCENT_NETWORK,
                         cfg=DESCENT_SIM)

    one = train("cmaes", evaluator(), seed=5, generations=2, popsize=12, workers=1)
    two = train("cmaes", evaluator(), seed=5, generations=2, popsize=12, workers=2)
    assert np.array_equal(one.weights, two.weights) and one.best_fitness == two.best_fitness
    # going down is what was simulated: the all-zero network (the hand posture) succeeds there
    f, res = evaluator()(np.zeros((1, 15)), noise_seed=1)
    assert res.success.all() and res.steps_climbed.tolist() == [2, 1] and f[0] > 150.0


def test_the_shipped_descent_artifact_is_a_descent_network():
    from b2p2_core.climbing.artifact import default_descent_weights_path
    from b2p2_core.climbing.network import DESCENT_NETWORK

    w, spec, doc = load_weights(default_descent_weights_path())
    assert w.shape == (15,) and spec == DESCENT_NETWORK
    assert doc["provenance"]["task"] == "descend" and doc["provenance"]["method"] in ("ga", "cmaes")
    assert doc["provenance"]["training_stairs"] and doc["provenance"]["command"].startswith("train_climber --descend")
