"""The tabular search (runtime/train/tabular.py): on a finite observation space the
search's steps go to Q-learning and the derivation graph is fitted to the table's greedy
actions; real gymnasium toy-text environments, real Q-learning, the hard tree scored."""

from conftest import EXAMPLES, ROOT

import btc
from btc.runtime.train import tabular
from btc.runtime.train.pipeline import search_model

CLIFF = ROOT / "benchmarks" / "new_tasks" / "cliff_walking.bt"
FROZEN = ROOT / "benchmarks" / "new_tasks" / "frozenlake.bt"


def test_it_applies_to_finite_observations_and_discrete_actions_only():
    assert tabular.applies(btc.load(CLIFF).task) and tabular.applies(btc.load(FROZEN).task)
    assert not tabular.applies(btc.load(EXAMPLES / "cartpole.bt").task)  # a Box
    assert not tabular.applies(btc.load(EXAMPLES / "minigrid_empty.bt").task)  # a dictionary with an image


def test_cliff_walking_gets_the_shortest_path():
    """PPO's searches never reached the goal here (-1000 at the step limit, every seed);
    the table's greedy policy, fitted into the paper's grammar at depth 3, walks the
    13-step path along the cliff."""
    rows: list = []
    result = btc.synthesize(CLIFF, search=30_000, finetune=0, eval_episodes=5, progress=lambda stage, row: rows.append((stage, row)))
    assert result.score.mean == -13.0 and result.score.std == 0.0
    search = result.stages[0]
    assert search.stage == "search" and search.note.startswith("Q-learning over 37 observations (")
    # the fit reports as it goes (a Taxi table's fit ran a minute with nothing printed)
    fit = [row for stage, row in rows if stage == "fit"]
    assert (
        fit and fit[0]["step"] == 0 and fit[0]["agreement"] is None and fit[-1]["of"] == 5 * (sum(tabular.FIT_STEPS) + tabular.FIT_STEPS[1])
    )
    assert [stage for stage, _ in rows].index("fit") > [stage for stage, _ in rows].index("search")


def test_a_share_reads_whole_only_where_it_is():
    assert tabular.share_text(1.0) == "100.0%" and tabular.share_text(0.9997) == "99.9%" and tabular.share_text(0.788) == "78.8%"


def test_same_seed_same_table_and_fit():
    program = btc.load(CLIFF)
    task, config = program.task, program.synth
    graph = btc.derivation_graph(program, config.depth)

    def run():
        table = tabular.q_learning(task, 5_000, config.gamma, 3)
        model, fit = tabular.fit_graph(lambda s: search_model(graph, task, config.replace(seed=s)), task, table, 3)
        return table, model, fit

    (t1, m1, f1), (t2, m2, f2) = run(), run()
    assert t1.returns == t2.returns and t1.visits == t2.visits
    assert all((t1.q[k] == t2.q[k]).all() for k in t1.q)
    assert f1 == f2
    assert all((a == b).all() for a, b in zip(m1.state_dict().values(), m2.state_dict().values()))


def test_tabular_0_searches_with_ppo():
    result = btc.synthesize(CLIFF, search=2_048, finetune=0, eval_episodes=2, tabular=0)
    assert not result.stages[0].note.startswith("Q-learning")


def test_a_search_of_no_steps_keeps_the_initial_graph():
    result = btc.synthesize(CLIFF, search=0, finetune=0, eval_episodes=1)
    assert result.stages[0].note == "Q-learning took no step: the graph keeps its initial parameters"
    assert result.score.episodes == 1


def test_ctrl_c_in_q_learning_keeps_the_tree_fitted_to_the_table_so_far():
    def stop(stage, row):
        if stage == "search":
            raise KeyboardInterrupt

    result = btc.synthesize(CLIFF, search=30_000, finetune=0, eval_episodes=1, progress=stop)
    assert result.interrupted and result.stages[0].note.startswith("Q-learning over ")
    assert result.env_steps == 2_048
    assert btc.show(result).startswith("cliff_walking (a tick that runs no action: ")  # a stopped run keeps its tree


def test_a_run_stopped_in_fine_tuning_resumes_from_the_saved_table_fit(tmp_path):
    small = {"search": 10_000, "finetune": 2_048, "eval_episodes": 2, "checkpoint_every": 2}
    whole = btc.synthesize(CLIFF, **small)
    path = tmp_path / "checkpoint.pt"

    def stop(stage, row):
        if stage == "finetune" and row.get("update") == 3:
            raise KeyboardInterrupt

    assert btc.synthesize(CLIFF, progress=stop, checkpoint=path, **small).interrupted
    seen = []
    resumed = btc.synthesize(CLIFF, progress=lambda stage, row: seen.append(stage), checkpoint=path, resume=True, **small)
    assert "search" not in seen  # Q-learning and the fit came back from the checkpoint
    assert resumed.stages[0].note == whole.stages[0].note
    assert btc.show(resumed) == btc.show(whole) and resumed.score.returns == whole.score.returns
