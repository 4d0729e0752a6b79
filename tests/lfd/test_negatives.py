"""Synthesis with a spec learned from accepted and rejected demonstrations (issue 19, item 4).

On DistShift3a the only route crosses a waypoint ``a`` that no demonstration on DistShift1
visits. The positive-only spec forbids ``a`` (it never saw it) and so finds no route; the spec
learned from the demonstrations and their failures (``synthesis-reach-negatives``) knows
``lava`` from the failures, keeps it forbidden, and lets planning smooth ``a`` in: it succeeds
exactly as often as the smoothed positive-only spec, with P(lava) 0. Values are exact
(:func:`lfd.exact.exact` on the replanned policy).

Every learner here is trained with ``eps = 0.05`` (the default, given explicitly): on these 100
demonstrations ``eps="auto"`` chooses 2.0 (the top of its grid, by a held-out gain of 0.001 nats
per symbol), a 17-state spec under which no controller reaches the goal even on DistShift3 (the
README's "Accepted and rejected traces" reports both).
"""

import numpy as np
import pytest

import envs
import lfd
from lfd.exact import exact
from lfd.learners.synthesis import planning_spec
from lfd.policies import load, policy_for_env

DS3A = "SlipperyDistShift3a-v0"
EPS = 0.05


@pytest.fixture(scope="module")
def trained(tmp_path_factory, oracle_demos, oracle_failures):
    demos = oracle_demos.concat(oracle_failures)
    mdp = envs.make_mdp(DS3A)
    out = {}
    for name, extra in (
        ("synthesis-reach", {}),
        ("synthesis-reach-smoothed", {}),
        ("synthesis-reach-negatives", {}),
        ("unsmoothed", {"smooth": 0.0}),
        ("synthesis-reach-edsm", {}),
        ("edsm-search-sinks-lr", {"algo": "edsm-search", "search_sinks": True, "search_lr": True}),
    ):
        method = {
            "unsmoothed": "synthesis-reach-negatives",
            "edsm-search-sinks-lr": "synthesis-reach-edsm",
        }.get(name, name)
        d = tmp_path_factory.mktemp(name)
        res = lfd.train(
            method, demos, seed=0, out=d, eval_episodes=20, eps=EPS, **extra
        )  # EPS is the default, which edsm accepts
        placed = policy_for_env(load(d / "policy.json"), DS3A)
        assert placed.replanned
        out[name] = (res, lfd.learners.get(method).learner().spec(d), exact(placed.policy, mdp))
    return out


def test_combined_spec_allows_the_unseen_waypoint_and_forbids_lava(trained):
    res, spec, e = trained["synthesis-reach-negatives"]
    assert e.p_success >= 0.99 and e.p_lava < 1e-12
    assert res.info["rejected_traces_learned_from"] == 50 and res.info["traces_learned_from"] == 100
    assert "lava" in spec.alphabet and "a" not in spec.alphabet
    # beside it: the positive-only spec finds no route; smoothing it finds the same one
    assert trained["synthesis-reach"][2].p_success == 0.0
    smoothed = trained["synthesis-reach-smoothed"][2]
    assert smoothed.p_success == pytest.approx(e.p_success, abs=1e-12)
    # without smoothing the combined spec forbids the unseen `a` too
    assert trained["unsmoothed"][2].p_success == 0.0


@pytest.mark.parametrize(
    "method", ["synthesis-reach-negatives", "synthesis-reach-edsm", "edsm-search-sinks-lr"]
)
def test_combined_spec_rejects_every_failure(trained, oracle_failures, oracle_demos, method):
    spec = trained[method][1]
    assert np.isneginf(spec.log_prob(oracle_failures.labels)).all()
    assert np.isfinite(spec.log_prob(oracle_demos.labels)).all()


def test_edsm_learns_empty_until_goal_never_lava(trained):
    """From the same demonstrations and failures EDSM learns two states: ``empty`` loops until
    ``atGoal``, after which the trace ends, and ``lava`` has probability 0; replanned on DistShift3a
    (``a`` smoothed in) it reaches the goal at the layout's optimal return with P(lava) 0."""
    res, spec, e = trained["synthesis-reach-edsm"]
    assert spec.n_states == 2 and set(spec.alphabet) == {"empty", "atGoal", "lava"}
    assert spec.prob(["empty"] * 20 + ["atGoal"]) > 0 and spec.prob(["empty"] * 3) == 0
    assert spec.prob(["empty", "lava", "empty", "atGoal"]) == 0
    mdp = envs.make_mdp(DS3A)
    assert e.p_success >= 0.99 and e.p_lava < 1e-12
    assert e.expected_return == pytest.approx(mdp.optimal_value, abs=1e-6)
    assert res.info["rejected_traces_learned_from"] == 50


def test_the_likelihood_ratio_search_is_the_librarys_and_plans_past_the_unseen_waypoint(
    trained, oracle_demos, oracle_failures
):
    """synthesis-reach-edsm with algo edsm-search, search_sinks and search_lr: its spec is
    learn_pdfa's with SearchConfig(sinks=True, lr=True) (and no eps), and replanned on
    DistShift3a it reaches the goal with P(lava) 0, as the other combined specs do. (On these
    demonstrations every variant of edsm-search learns this spec, so the arguments that reach the
    learner are checked by test_the_search_settings_reach_the_learner.)"""
    from automata import SearchConfig, isomorphic, learn_pdfa

    res, spec, e = trained["edsm-search-sinks-lr"]
    want = learn_pdfa(
        [t for t, ok in zip(oracle_demos.labels, oracle_demos.accepted) if ok],
        "edsm-search",
        rejected=[t for t, ok in zip(oracle_failures.labels, oracle_failures.accepted) if not ok],
        search=SearchConfig(sinks=True, lr=True),
    )
    assert isomorphic(spec, want)
    assert e.p_success >= 0.99 and e.p_lava < 1e-12
    assert res.info["rejected_traces_learned_from"] == 50


@pytest.mark.parametrize("stutter", [0.0, 0.5])
def test_the_search_settings_reach_the_learner(tmp_path, monkeypatch, oracle_demos, oracle_failures, stutter):
    """lfd.train with search_sinks and search_lr gives learn_pdfa edsm-search's
    SearchConfig(sinks=True, lr=True) and no eps, on the plain path and through learn_stuttered;
    without them, edsm-search's default SearchConfig and the eps (recorded arguments: on these
    demonstrations every variant learns the same spec, so the spec alone could not tell)."""
    from automata import SearchConfig
    from lfd.learners import synthesis

    calls = []
    real = synthesis.learn_pdfa

    def recording(*args, **kw):
        calls.append(kw)
        return real(*args, **kw)

    monkeypatch.setattr(synthesis, "learn_pdfa", recording)
    demos = oracle_demos.concat(oracle_failures)
    for i, (extra, search, eps) in enumerate(
        (
            ({"search_sinks": True, "search_lr": True}, SearchConfig(sinks=True, lr=True), None),
            ({}, SearchConfig(), EPS),
        )
    ):
        lfd.train(
            "synthesis-reach-edsm",
            demos,
            seed=0,
            out=tmp_path / str(i),
            eval_episodes=2,
            algo="edsm-search",
            stutter=stutter,
            **extra,
        )
        assert (
            calls[-1]["search"] == search and calls[-1]["eps"] == eps and calls[-1]["algo"] == "edsm-search"
        )
    assert len(calls) == 2


def test_the_search_settings_are_edsm_searchs_and_lr_takes_no_eps():
    from automata import SearchConfig
    from lfd.learners.synthesis import SynthesisConfig

    cfg = SynthesisConfig(algo="edsm-search", learn_from="both", search_sinks=True, search_lr=True)
    assert cfg.search == SearchConfig(sinks=True, lr=True) and cfg.learn_eps is None
    assert SynthesisConfig(algo="edsm-search", learn_from="both").search == SearchConfig()
    assert SynthesisConfig(algo="edsm-hoeffding", learn_from="both").search is None
    for name in ("search_sinks", "search_lr"):
        with pytest.raises(ValueError, match=f"{name} is an option of algo edsm-search, not edsm-hoeffding"):
            SynthesisConfig(algo="edsm-hoeffding", learn_from="both", **{name: True})
    for eps in (0.1, "auto"):
        with pytest.raises(ValueError, match="which search_lr replaces"):
            SynthesisConfig(algo="edsm-search", learn_from="both", search_lr=True, eps=eps)


def test_the_search_settings_at_their_defaults_keep_earlier_cache_keys():
    """search_sinks and search_lr came after comparisons had cached their runs: at their defaults
    they are left out of describe (the cache folders' hash and the run stamp), set they are in."""
    from lfd.learners.synthesis import LATE_SETTINGS

    learner = lfd.learners.get("synthesis-reach-edsm").learner()
    entry = lfd.learners.get("synthesis-reach-edsm")
    d = learner.describe(entry.config())
    assert not set(LATE_SETTINGS) & set(d) and "algo" in d and "stutter" in d
    d = learner.describe(entry.config(algo="edsm-search", search_lr=True))
    assert d["search_lr"] is True and "search_sinks" not in d


def test_lava_is_unsafe_for_the_combined_spec_and_unseen_for_the_smoothed_one(trained):
    """Planned on DistShift3a's labels, the smoothed positive-only spec skips ``lava`` like any
    label it never saw (only the episode's end at lava keeps the plan out of it); the combined
    spec saw ``lava`` in failures and gives a trace through it probability 0."""
    labels = envs.make_mdp(DS3A).labels
    through_lava = ["empty"] * 6 + ["lava"] + ["empty"] * 7 + ["atGoal"]
    via_a = ["empty"] * 6 + ["a"] + ["empty"] * 7 + ["atGoal"]
    smoothed = planning_spec(trained["synthesis-reach-smoothed"][1], "learned", 0.01, labels)
    combined = planning_spec(trained["synthesis-reach-negatives"][1], "learned", 0.01, labels)
    assert smoothed.prob(through_lava) > 0 and combined.prob(through_lava) == 0
    assert smoothed.prob(via_a) > 0 and combined.prob(via_a) > 0


@pytest.mark.parametrize("method", ["synthesis-reach-negatives", "synthesis-reach-edsm"])
def test_stuttered_spec_learns_from_the_failures_too(tmp_path, oracle_demos, oracle_failures, method):
    """With ``stutter`` (labels collapsed, then repeated) the learners of rejected traces still
    learn from the failures: ``lava`` is in the spec's alphabet (seen and forbidden, not unseen),
    every failure has probability 0 and every demonstration > 0; ``eps`` is ignored by EDSM."""
    demos = oracle_demos.concat(oracle_failures)
    res = lfd.train(method, demos, seed=0, out=tmp_path, eval_episodes=5, eps=EPS, stutter=0.5)
    spec = lfd.learners.get(method).learner().spec(tmp_path)
    assert res.info["rejected_traces_learned_from"] == 50
    assert "lava" in spec.alphabet
    assert np.isneginf(spec.log_prob(oracle_failures.labels)).all()
    assert np.isfinite(spec.log_prob(oracle_demos.labels)).all()


@pytest.mark.parametrize("algo", ["alergia-negative", "edsm", "edsm-hoeffding", "edsm-search"])
def test_stutter_refuses_a_rejected_trace_that_collapses_to_an_accepted_one(algo):
    """With stutter, ``empty atGoal`` (rejected) and ``empty empty atGoal`` (accepted) are one
    collapsed trace: the error names both, instead of learn_pdfa's "labelled both ways"."""
    import envs
    from lfd.learners.synthesis import learn_stuttered

    mdp = envs.make_mdp("SlipperyDistShift1-v0")
    acc, rej = [["empty", "empty", "atGoal"], ["empty", "lava"]], [["empty", "atGoal"]]
    with pytest.raises(
        ValueError,
        match=r"rejected trace \['empty', 'atGoal'\] and the accepted trace "
        r"\['empty', 'empty', 'atGoal'\] both collapse",
    ):
        learn_stuttered(acc, mdp, 0.5, algo=algo, rejected=rej)
    spec = learn_stuttered(acc, mdp, 0.5, algo=algo, rejected=[["lava"]])  # no collision: learned
    assert np.isneginf(spec.log_prob([["lava"]])).all() and np.isfinite(spec.log_prob(acc)).all()


def test_both_needs_the_negative_learner():
    from lfd.learners.synthesis import SynthesisConfig

    with pytest.raises(ValueError, match="alergia-negative"):
        SynthesisConfig(learn_from="both")
    with pytest.raises(ValueError, match="learn_from=both"):
        SynthesisConfig(algo="alergia-negative")


@pytest.mark.parametrize("eps", [0.3, "0.3", "auto"])
def test_eps_with_a_learner_that_has_none_is_an_error(tmp_path, eps):
    """edsm and dfasat have no parameter: an eps other than the default is refused, in Python and
    from the CLI (one error line, nothing written), where it used to be ignored."""
    from typer.testing import CliRunner

    from lfd.cli import app
    from lfd.learners.synthesis import EPS_DEFAULT, SynthesisConfig

    for algo in ("edsm", "dfasat"):
        with pytest.raises(ValueError, match=f"algo {algo} has no parameter"):
            SynthesisConfig(algo=algo, learn_from="both", eps=eps)
        assert SynthesisConfig(algo=algo, learn_from="both").eps == EPS_DEFAULT
    for algo in ("alergia-negative", "edsm-hoeffding", "edsm-search"):  # theirs is ALERGIA's
        assert SynthesisConfig(algo=algo, learn_from="both", eps=eps).eps == (eps if eps == "auto" else 0.3)
    out = tmp_path / "c"
    for only in ([], ["--method", "bc"]):  # checked even where the method named by --set does not run
        r = CliRunner().invoke(
            app, ["compare", "--tiny", "--out", str(out), *only, "--set", f"synthesis-reach-edsm.eps={eps}"]
        )
        assert r.exit_code == 2 and "synthesis-reach-edsm's settings (--set" in r.stderr, r.output
        assert "has no parameter" in r.stderr, r.output
        assert len(r.stderr.strip().splitlines()) == 1 and not out.exists(), r.output


@pytest.mark.slow
def test_the_comparison_records_failures_for_the_learner_of_rejected_traces(tmp_path):
    """A pipeline of the comparison with ``n_failures``: the demonstrations folder holds the
    failures labelled rejected, synthesis-reach-negatives learns from them, BC does not (the
    expert at its fast preset, about 40k steps, so that its demonstrations reach the goal)."""
    import json

    from lfd.demos import load_demos
    from lfd.experiments.compare import CompareConfig
    from lfd.experiments.layout import RunLayout
    from lfd.experiments.pipeline import run_pipeline

    env = "SlipperyDistShift1-v0"
    cfg = CompareConfig(
        train_envs=(env,),
        eval_envs=(env,),
        seeds=(0,),
        methods=("bc", "synthesis-reach-negatives"),
        n_demos=5,
        n_failures=4,
        failure_epsilon=1.0,
        settings={"bc": {"n_epochs": 1}},
        eval_episodes=5,
        train_eval_episodes=5,
        slip_forward=(0.0,),
    )
    layout = RunLayout(tmp_path, cfg)
    run_pipeline(env, 0, layout)
    demos = load_demos(layout.demos(env, 0))
    assert len(demos) == 9 and demos.failure_episodes == [5, 6, 7, 8]
    assert not any(demos.accepted[5:])

    def metrics(m):
        return json.loads((layout.method(env, 0, m) / "metrics.json").read_text())

    assert metrics("bc")["demonstrations"] == 5
    neg = metrics("synthesis-reach-negatives")
    assert neg["demonstrations"] == 9 and neg["rejected_traces_learned_from"] >= 4


@pytest.mark.parametrize(
    "args, message",
    [
        (["--failures", "-1"], "--failures must be at least 0"),
        (["--failures", "5", "--failure-epsilon", "1.5"], "--failure-epsilon must be in [0, 1]"),
    ],
)
def test_compare_failures_bad_input_is_one_error(tmp_path, args, message):
    from typer.testing import CliRunner

    from lfd.cli import app

    r = CliRunner().invoke(app, ["compare", "--tiny", "--out", str(tmp_path / "c"), *args])
    assert r.exit_code == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.output
    assert not (tmp_path / "c").exists()
