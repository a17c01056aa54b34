"""The public Python API end to end: the README's session, settings by keyword checked as
the synth block checks them, errors with their place, Policy in a plain gymnasium loop."""

import re

import gymnasium as gym
import numpy as np
import pytest
from conftest import EXAMPLES, ROOT
from test_cli import _Scripted

import btc

HAND = EXAMPLES / "cartpole_hand.bt"


def readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    match = re.search(r"<!-- api-example -->\n```python\n(.*?)```", text, re.S)
    assert match, "README.md has no api-example block"
    return match.group(1)


@pytest.mark.slow
def test_the_readme_session_runs_as_written(tmp_path, monkeypatch, capsys):
    (tmp_path / "examples").symlink_to(EXAMPLES)
    monkeypatch.chdir(tmp_path)
    exec(compile(readme_example(), "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "['cartpole.c', 'cartpole.h']" in out
    assert (tmp_path / "build" / "cartpole.c").exists() and (tmp_path / "build" / "cartpole.h").exists()


def program_with_synth(setting: str) -> str:
    text = (EXAMPLES / "cartpole.bt").read_text()
    return text.replace("    seed     = 0\n", f"    seed     = 0\n    {setting}\n")


@pytest.mark.parametrize(
    "keyword, value, line",
    [
        ("serch", 100, "serch = 100"),
        ("gamma", 1.5, "gamma = 1.5"),
        ("epochs", 2.5, "epochs = 2.5"),
        ("temperature", 0, "temperature = 0"),
    ],
)
def test_a_keyword_gets_the_message_the_synth_block_would(keyword, value, line):
    program = btc.load(EXAMPLES / "cartpole.bt")
    with pytest.raises(btc.CompileError) as api:
        btc.synthesize(program, **{keyword: value})
    with pytest.raises(btc.CompileError) as block:
        btc.loads(program_with_synth(line), "cartpole.bt")
    assert api.value.message == block.value.message
    number = program_with_synth(line).split("\n").index(f"    {line}") + 1
    column = 5 if keyword == "serch" else 5 + line.index("=") + 2  # the name, or the value
    assert (block.value.file, block.value.line, block.value.col) == ("cartpole.bt", number, column)


def test_messages_of_the_config_itself():
    with pytest.raises(ValueError, match=r"^unknown synth setting 'serch'; did you mean 'search'\?$"):
        btc.SynthConfig().replace(serch=1)
    with pytest.raises(ValueError, match=r"^synth setting 'gamma' must be between 0 and 1$"):
        btc.SynthConfig(gamma=1.5)
    config = btc.SynthConfig(search=20000.0, extract="fallback:0.2:descending")
    assert config.search == 20000 and isinstance(config.search, int)
    assert config.extract == btc.Extract("fallback", 0.2, "descending")
    assert config.overrides() == {"search": 20000, "extract": btc.Extract("fallback", 0.2, "descending")}
    assert config.total_steps == 20000 + 50000 + 0


def test_compile_errors_carry_their_place_and_the_cli_report():
    with pytest.raises(btc.CompileError) as e:
        btc.loads('task t {\n    env = gym("CartPole-v9")\n}\n', name="mine.bt")
    err = e.value
    assert (err.file, err.line, err.col) == ("mine.bt", 2, 15)
    assert str(err) == (
        "mine.bt:2:15: error: unknown gymnasium environment 'CartPole-v9'; did you mean 'CartPole-v1'?\n"
        '        env = gym("CartPole-v9")\n'
        "                  ^~~~~~~~~~~~~"
    )


def test_policy_in_a_plain_gymnasium_loop_scores_what_evaluate_scores():
    program = btc.load(HAND)
    policy = btc.Policy(program)
    env = gym.make("CartPole-v1")
    returns = []
    for i in range(3):
        obs, _ = env.reset(seed=10 + i)
        policy.reset()
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    score = btc.evaluate(program, episodes=3, seed=10)
    assert score.returns == returns and score.env_id == "CartPole-v1" and score.seed == 10


def play(policy, env, seeds) -> list:
    returns = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        policy.reset()
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    return returns


SUBSET_MOUNTAINCAR = """task mc {
    env     = gym("MountainCar-v0")
    input x = obs as [position, velocity]
    actions = subset(go_left = 0, go_right = 2)
}
tree swing {
    fallback {
        seq { affine(x, w = [0, 1], b = 0) constant(a = [0, 1]) }
        constant(a = [1, 0])
    }
}
"""


@pytest.mark.parametrize("case", ["minigrid", "subset", "discrete"])
def test_policy_takes_the_environments_own_observations_and_returns_its_actions(case):
    """``Policy.act`` reads what ``gym.make`` gives (MiniGrid's dictionary, FrozenLake's
    integer) and returns the environment's action (``subset``: the environment's index,
    go_right = 2), so a plain loop scores what ``btc.evaluate`` scores; ``make_env`` is
    that plain environment."""
    if case == "minigrid":
        program, env_id, seeds = btc.load(EXAMPLES / "minigrid_hand.bt"), "MiniGrid-SimpleCrossingS9N1-v0", range(2)
    elif case == "subset":
        program, env_id, seeds = btc.loads(SUBSET_MOUNTAINCAR, "mc.bt"), "MountainCar-v0", range(2)
    else:
        from test_obs_spaces import FROZENLAKE

        program, env_id, seeds = btc.loads(FROZENLAKE, "frozenlake.bt"), "FrozenLake-v1", range(3)
    import minigrid  # noqa: F401  (registers the MiniGrid ids with gymnasium)

    policy = btc.Policy(program)
    returns = play(policy, gym.make(env_id, **program.task.env_kwargs), seeds)
    assert returns == btc.evaluate(program, episodes=len(seeds), seed=0).returns == play(policy, policy.make_env(), seeds)
    if case == "subset":
        assert returns[0] > -200  # it swings up: go_right reached the environment as 2, not 1 ("no push")
        assert policy.act(np.array([-0.5, 0.01])) == 2
    assert policy.make_env().spec.id == env_id


class _NaNObservation(_Scripted):
    """Episodes (5 steps) whose second step's observation is NaN."""

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        obs[0] = np.nan if self.t == 2 else 0.0
        return obs, reward, terminated, truncated, info


gym.register("btc-test/NaNObservation-v0", entry_point=_NaNObservation, max_episode_steps=5)

NAN_OBSERVATION = """task t {
    env     = gym("btc-test/NaNObservation-v0")
    input x = obs
}
tree t {
    fallback {
        affine(x, w = [1, 0], b = -1)
        constant(a = [1, 0])
    }
}
"""


def test_a_fine_tuning_budget_too_small_for_an_update_says_so():
    result = btc.synthesize(EXAMPLES / "cartpole.bt", search=512, finetune=300, eval_episodes=2)
    assert result.stages[2].note == "kept the extracted tree: its budget could not pay for one update and the evaluation after it"


def test_loads_without_a_name_names_the_source_as_a_string():
    with pytest.raises(btc.CompileError) as e:
        btc.loads("tas x {", name=None)  # type: ignore[arg-type]
    assert e.value.file == "<string>" and str(e.value).startswith("<string>:1:1: error: ")


def test_an_observation_the_policy_refuses_is_not_counted_as_a_step():
    """Found by a probe: three refused observations made a NaN's report say step 4."""
    program = btc.loads(NAN_OBSERVATION, "t.bt")
    policy = btc.Policy(program)
    policy.reset()
    for _ in range(3):
        with pytest.raises(ValueError, match="has shape"):
            policy.act(np.zeros(3))
    with pytest.raises(btc.CompileError) as e:
        policy.act(np.full(2, np.nan))
    assert " at step 1 since reset()" in e.value.message


def test_policy_stops_at_a_nan_with_the_error_evaluate_gives():
    """Found by a probe: ``btc.Policy`` ticked a NaN observation on (the condition failed
    and the next branch acted) where ``btc.evaluate`` stops at the node; it is strict as
    evaluate is, and ``strict=False`` ticks on as training does."""
    program = btc.loads(NAN_OBSERVATION, "t.bt")
    with pytest.raises(btc.CompileError) as evaluated:
        btc.evaluate(program, episodes=1)
    policy = btc.Policy(program)
    env = policy.make_env()
    obs, _ = env.reset(seed=0)
    policy.reset()
    for _ in range(2):
        obs, *_ = env.step(policy.act(obs))
    with pytest.raises(btc.CompileError) as acted:
        policy.act(obs)  # the third step's: the NaN
    hint = "; the observation holds nan: check the environment and the task's inputs"
    assert evaluated.value.message == "condition 'affine' got nan in its argument 'x' at step 3 of the episode from reset(seed = 0)" + hint
    assert acted.value.message == "condition 'affine' got nan in its argument 'x' at step 3 since reset()" + hint
    assert (acted.value.file, acted.value.line, acted.value.col) == (evaluated.value.file, evaluated.value.line, evaluated.value.col)
    assert (acted.value.file, acted.value.line, acted.value.col) == ("t.bt", 7, 9)  # the call in the tree
    assert play(btc.Policy(program, strict=False), env, [0]) == [5.0]


def test_export_returns_the_files_and_writes_them_when_asked(tmp_path):
    program = btc.load(HAND)
    files = btc.export(program, "python")
    assert list(files) == ["cartpole.py"] and files.paths == []
    written = btc.export(program, "c", tmp_path)
    assert sorted(written) == ["cartpole.c", "cartpole.h"]
    assert [p.split("/")[-1] for p in written.paths] == list(written)
    assert (tmp_path / "cartpole.c").read_text() == written["cartpole.c"]
    with pytest.raises(btc.CompileError, match=r"exists: pass force=True to overwrite it, or choose another out$"):
        btc.export(program, "c", tmp_path)  # the API's own words, not the CLI's --force and -o
    with pytest.raises(btc.CompileError, match=r"out x\.c: this target writes cartpole\.h and cartpole\.c, so out names a directory"):
        btc.export(program, "c", "x.c")
    btc.export(program, "c", tmp_path, force=True)
    assert set(btc.TARGETS) == {"python", "c", "btcpp", "dot"}


def test_a_synthesis_saves_what_btc_synth_writes_and_its_tree_reloads(tmp_path):
    result = btc.synthesize(EXAMPLES / "cartpole.bt", search=2000, finetune=6000, eval_episodes=5, seed=1)
    assert result.score.episodes == 5 and result.config.seed == 1
    assert [row["stage"] for row in result.metrics][0] == "search" and result.metrics[-1]["stage"] == "finetune"
    paths = result.save(tmp_path / "out")
    assert sorted(p.split("/")[-1] for p in paths) == sorted(
        ["graph.pt", "metrics.csv", "learning_curve.png", "architectures.txt", "extracted.bt", "cartpole.bt"]
    )
    again = btc.load(tmp_path / "out" / "cartpole.bt")
    assert btc.evaluate(again, episodes=5).returns == result.score.returns
    assert btc.show(again) == btc.show(result)
    with pytest.raises(btc.CompileError, match="is not empty: choose another directory, or pass force=True to replace btc's files there"):
        result.save(tmp_path / "out")
    assert np.isfinite(result.seconds) and result.env_steps <= 8000


def test_each_stage_reports_its_score_and_what_it_kept():
    """With fine-tuning's learning rate 0 no candidate can beat the extracted tree, and the
    run says so; every stage's score is there, the search's soft, the others' hard."""
    seen = []
    result = btc.synthesize(
        EXAMPLES / "cartpole.bt", search=3000, finetune=3000, finetune_lr=0, polish=1500, eval_episodes=5, on_stage=seen.append
    )
    assert [s.stage for s in result.stages] == ["search", "extract", "finetune", "polish", "final"]
    assert seen == result.stages
    search, extract, finetune, polish, final = result.stages
    soft = [r["mean_return"] for r in result.metrics if r["stage"] == "search"]
    assert search.soft == soft[-1] and search.hard is None
    assert extract.hard.episodes == 10 and finetune.hard.mean == extract.hard.mean
    assert finetune.note == "kept the extracted tree: no evaluation beat it"
    assert final.hard is result.score
    assert finetune.line().startswith("finetune: hard tree ")
    assert finetune.line().endswith(" over 10 episodes — kept the extracted tree: no evaluation beat it")
    assert polish.note in (
        "",
        "kept its input tree: no candidate beat it on validation",
        "kept its input tree: the budget held no generation",
    )


def test_a_stage_line_says_what_it_could_not_measure():
    """A search in which no episode ended has no training return, and an evaluation the
    budget ended inside scored nothing: the lines say so (they printed a bare "search:"
    and "nan ± nan over 0 episodes")."""
    from btc.runtime.evaluate import Score
    from btc.runtime.train.pipeline import StageReport

    unscored = Score(float("nan"), float("nan"), 0, 0.0, None, [])
    assert StageReport("search").line() == "  search: no training episode ended"
    assert StageReport("extract", hard=unscored, note="greedy()").line() == (
        " extract: hard tree not scored: the budget ended inside its first episodes — greedy()"
    )


def test_a_search_that_saw_no_signal_says_so():
    """MountainCar pays -1 a step wherever a short random search goes and ends its episodes
    by the time limit only: nothing told the actions apart, and the search's report says
    so (with ω held, as by default, or stepped on noise); CartPole's falls are signal."""
    for wait, what in ((1, "ω kept its initial weights"), (0, "ω stepped on noise")):
        result = btc.synthesize(EXAMPLES / "mountaincar.bt", search=2048, polish=0, eval_episodes=2, arch_wait=wait)
        assert result.stages[0].note == f"no step told the actions apart (no episode ended, every reward the same): {what}"
        assert (
            result.stages[0]
            .line()
            .endswith(f"(training return) — no step told the actions apart (no episode ended, every reward the same): {what}")
        )
    assert btc.synthesize(EXAMPLES / "cartpole.bt", search=512, finetune=0, eval_episodes=2).stages[0].note == ""


BLACKJACK = """
task bj {
    env     = gym("Blackjack-v1", max_episode_steps = 50)
    input x = obs
}
grammar {
    BT   := seq(Cond, BT) | Act
    Cond := affine(x)
    Act  := constant()
}
"""


def test_a_search_of_short_episodes_says_how_many_transitions_its_steps_held():
    """Found by a probe: a PPO search on Blackjack (episodes of one or two steps) trained
    on about half its steps, the rest the vector environments' resets, and said nothing."""
    program = btc.loads(BLACKJACK, "bj.bt")
    result = btc.synthesize(program, search=1024, finetune=0, eval_episodes=2, tabular=0)
    note = result.stages[0].note
    transitions = result.run.search.env_steps
    assert transitions < 0.9 * 1024
    assert note == (
        f"its 1,024 steps held {transitions:,} transitions: the environments spend a step on each episode's reset, "
        "and these episodes are short"
    )


def test_input_vector_is_what_the_trees_conditions_read():
    """``btc.input_vector``: the task's inputs for one raw observation (MiniGrid's
    dictionary as gymnasium returns it, or the flat vector of the task's own environment),
    in the order ``btc.show`` names them."""
    import minigrid  # noqa: F401  (registers the environments)

    program = btc.load(EXAMPLES / "minigrid_empty.bt")
    assert program.task is not None
    names = program.task.inputs[0].components
    raw_env = gym.make("MiniGrid-Empty-5x5-v0", agent_start_pos=None)
    task_env = program.task.make_env()  # the runtime's view: the dictionary as one flat vector
    for seed in range(5):
        raw, _ = raw_env.reset(seed=seed)
        flat, _ = task_env.reset(seed=seed)
        x = btc.input_vector(program, raw)
        assert x.shape == (10,) and x.dtype == np.float64
        assert np.array_equal(x, btc.input_vector(program, flat))
        assert list(x[names.index("east") :]) == [float(raw["direction"] == d) for d in range(4)]
        o = raw["image"][:, :, 0]
        assert x[names.index("front_is_clear")] == float(o[3, 5] in (1, 8))  # empty or goal: Empty has nothing else
        assert x[names.index("goal_present")] == float((o == 8).any())
    with pytest.raises(ValueError, match="shape"):
        btc.input_vector(program, np.zeros(3))
    with pytest.raises(ValueError, match="Box observation"):
        btc.input_vector(HAND, {"x": 1})


def test_wrong_arguments_of_the_api_say_what_was_expected(tmp_path):
    """Found by a probe: these raised AttributeError, KeyError, IndexError or
    gymnasium's own errors from deep inside, or returned a NaN score."""
    from test_obs_spaces import BLACKJACK

    assert btc.loads((EXAMPLES / "cartpole_hand.bt").read_bytes(), "hand.bt").trees[0].name == "cartpole"
    assert btc.configure(EXAMPLES / "cartpole.bt", seed=np.int64(3)).seed == 3  # a path, and numpy's integers
    with pytest.raises(TypeError, match="expected a btc.Program or the path of a .bt file, not NoneType"):
        btc.configure(None)
    with pytest.raises(btc.CompileError, match="synth setting 'gamma' takes a finite number, not nan"):
        btc.configure(EXAMPLES / "cartpole.bt", gamma=float("nan"))
    with pytest.raises(btc.CompileError, match=r"synth setting 'seed' takes a whole number below 2\^63"):
        btc.configure(EXAMPLES / "cartpole.bt", seed=2**70)  # torch's generators overflowed
    with pytest.raises(btc.CompileError, match=r"synth setting 'lr' takes a number within ±3.4e38"):
        btc.configure(EXAMPLES / "cartpole.bt", lr=1e39)  # float32 parameters overflowed
    with pytest.raises(btc.CompileError, match=r"a seed is a whole number below 2\^63"):
        btc.sweep(EXAMPLES / "cartpole.bt", [2**64], "unused")
    with pytest.raises(TypeError, match="name takes the exported module's or tree's name, as text, not int"):
        btc.export(HAND, "c", name=5)
    with pytest.raises(ValueError, match="which no UTF-8 file can hold"):
        btc.loads("const a = 1 \ud800")
    with pytest.raises(ValueError, match="threshold is a number"):
        btc.Extract(threshold="a")
    with pytest.raises(ValueError, match=r"soft_inputs takes a batch of observations \[batch, 4\], not \[2, 3\]"):
        btc.soft_inputs(btc.load(EXAMPLES / "cartpole.bt"), np.zeros((2, 3)))
    with pytest.raises(TypeError, match="history_features takes a btc.soft_model"):
        btc.history_features(None)
    with pytest.raises(ValueError, match="temperature must be a number > 0, not 0"):
        btc.soft_model(EXAMPLES / "cartpole.bt", temperature=0)
    with pytest.raises(ValueError, match="episodes must be a whole number >= 1, not 0"):
        btc.evaluate(HAND, episodes=0)
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, not -1"):
        btc.evaluate(HAND, seed=-1)
    with pytest.raises(TypeError, match="env takes a gymnasium id or the language's env expression, as text"):
        btc.evaluate(HAND, env=gym.make("CartPole-v1"))
    with pytest.raises(KeyError, match="no report 'nope': the task reports nothing"):
        btc.evaluate(HAND, episodes=1).metric("nope")
    with pytest.raises(ValueError, match="synth setting 'polish_population' must be >= 2"):
        btc.polish(HAND, 100, population=0)
    polished = btc.polish(HAND, 100)
    assert btc.show(polished) == btc.show(polished.program)
    with pytest.raises(ValueError, match="blackjack's observation is a tuple of 3 entries, not \\(15, 10\\)"):
        btc.Policy(btc.loads(BLACKJACK, "bj.bt")).act((15, 10))
    with pytest.raises(ValueError, match="this one has no 'direction'"):
        btc.Policy(EXAMPLES / "minigrid_hand.bt").act({"image": np.zeros((7, 7, 3))})
    with pytest.raises(btc.CompileError, match="a sweep's seeds are its own"):
        btc.sweep(EXAMPLES / "cartpole.bt", [0], "unused", grid={"seed": [1, 2]})
    with pytest.raises(btc.CompileError, match="a seed is given twice"):
        btc.sweep(EXAMPLES / "cartpole.bt", [0, 0], "unused")
    with pytest.raises(ValueError, match="workers must be a whole number >= 1, not 0"):
        btc.sweep(EXAMPLES / "cartpole.bt", [0], "unused", workers=0)
    # a second probe: Python's own errors from deep inside (os.fspath, 'int' not callable mid-run), or nothing at all
    with pytest.raises(
        TypeError, match=r"btc.load takes the path of a .bt file, a str or os.PathLike, not NoneType \(btc.loads takes its text\)"
    ):
        btc.load(None)
    with pytest.raises(TypeError, match="out is where the files go .*, a str or os.PathLike, not int"):
        btc.export(HAND, "python", out=5)
    with pytest.raises(TypeError, match="checkpoint is the file the run saves to, a str or os.PathLike, not int"):
        btc.synthesize(EXAMPLES / "cartpole.bt", checkpoint=5)
    victim = tmp_path / "mine.bt"
    victim.write_text("# a user's file")
    with pytest.raises(btc.CompileError, match="holds a file that is not a btc checkpoint: give another path"):
        btc.synthesize(EXAMPLES / "cartpole.bt", checkpoint=victim)  # it was written over
    assert victim.read_text() == "# a user's file"
    with pytest.raises(TypeError, match="progress is called as the run goes: give a function, not int"):
        btc.synthesize(EXAMPLES / "cartpole.bt", progress=5)  # it failed at the first update
    with pytest.raises(TypeError, match="progress is called as the run goes"):
        btc.evaluate(HAND, progress=5)
    with pytest.raises(TypeError, match='seeds are a list, a range or text like "0-9", not NoneType'):
        btc.sweep(EXAMPLES / "cartpole.bt", None, "unused")
    with pytest.raises(TypeError, match="grid's values of 'lr' are a list of the values to try, not float"):
        btc.sweep(EXAMPLES / "cartpole.bt", [0], "unused", grid={"lr": 0.1})
    with pytest.raises(TypeError, match="sweep_table takes what btc.sweep returned, not NoneType"):
        btc.sweep_table(None)
    with pytest.raises(ValueError, match=r"soft_inputs takes a batch of observations \[batch, …\], not one number"):
        btc.soft_inputs(HAND, None)
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, not -1"):
        btc.soft_model(EXAMPLES / "cartpole.bt", seed=-1)
    assert btc.soft_inputs(HAND, np.zeros((2, 4)))["x"].shape == (2, 4)  # a path, as every other function takes
    with pytest.raises(btc.CompileError, match="no tree 'x': a Polished holds one tree, its own"):
        btc.show(polished, tree="x")  # the name was ignored
    assert btc.input_vector(polished, np.zeros(4)).shape == (4,)  # what one function returns, another takes


def test_anytime_snapshots_are_programs_of_each_stage_and_leave_the_run_as_it_was():
    """``anytime(stage, row, snapshot)``: each stage's tree as it stands after every update
    or generation, a program that evaluate and show take; building and scoring them does
    not change the run (the same final tree as a run without them)."""
    seen = []

    def anytime(stage, row, snapshot):
        program = snapshot()
        assert isinstance(program, btc.Program) and len(program.trees) == 1
        seen.append((stage, row["step"], btc.show(program), btc.evaluate(program, episodes=2).mean))

    settings = dict(search=3000, finetune=3000, polish=10_000, eval_episodes=5)
    watched = btc.synthesize(EXAMPLES / "cartpole.bt", anytime=anytime, **settings)
    plain = btc.synthesize(EXAMPLES / "cartpole.bt", **settings)
    assert btc.show(watched) == btc.show(plain)
    stages = [s for s, *_ in seen]
    assert stages == sorted(stages, key=["search", "finetune", "polish"].index) and set(stages) == {"search", "finetune", "polish"}
    assert stages == [m["stage"] for m in plain.metrics]  # one snapshot per progress row
    searched = [text for s, _, text, _ in seen if s == "search"]
    assert len(set(searched)) > 1  # the search's parameters move, and its snapshots with them


def test_a_temperature_too_small_for_float32_is_a_setting_error():
    """Found by a probe: ``temperature = 1e-320`` passed "> 0" and the search stopped at
    stdlib's affine node with a NaN gradient; the bound says what a temperature can be."""
    for name in ("temperature", "finetune_temperature", "search_anneal"):
        with pytest.raises(btc.CompileError, match=f"synth setting '{name}' must be (>= 1e-06|between 1e-06 and 1)"):
            btc.configure(EXAMPLES / "cartpole.bt", **{name: 1e-320})


def test_policy_says_what_an_observation_of_the_wrong_shape_or_kind_should_be():
    policy = btc.Policy(EXAMPLES / "cartpole_hand.bt")
    with pytest.raises(ValueError, match=r"^one observation of cartpole has shape \(4,\), not \(3,\)$"):
        policy.act([1, 2, 3])
    with pytest.raises(ValueError, match=r"^one observation of cartpole is \(4,\) numbers, not 'abc'$"):
        policy.act("abc")
