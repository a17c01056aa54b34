"""``btc eval --video DIR``: the hard tree's episodes recorded with gymnasium's
RecordVideo (one MP4 per episode; it needs moviepy, in the ``video`` extra)."""

from __future__ import annotations

from ._source import CompileError


def record(program, tree, directory: str, episodes: int, seed: int, env_id: str | None):
    """Score the tree as ``btc eval`` does while recording every episode."""
    import gymnasium as gym

    from btc.runtime.evaluate import run_episodes
    from btc.runtime.tick import TreePolicy

    try:
        import moviepy  # noqa: F401  (RecordVideo's encoder)
    except ImportError:
        raise CompileError(None, "--video needs moviepy: pip install 'btc[video]'") from None
    import os

    # frames are rendered off screen: without this, pygame's SDL reports a missing
    # display (XDG_RUNTIME_DIR) on stderr where there is none
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    if not os.environ.get("DISPLAY"):  # MuJoCo renders through EGL without one (GLFW needs a display)
        os.environ.setdefault("MUJOCO_GL", "egl")
    task = program.task

    def make_env(other: str | None = None):
        env = task.make_env(other, render_mode="rgb_array")
        return gym.wrappers.RecordVideo(env, directory, episode_trigger=lambda _: True, name_prefix=tree.name, disable_logger=True)

    try:
        return run_episodes(TreePolicy(task, tree.root, strict=True), task, episodes, seed, env_id, make_env=make_env)
    except Exception as e:  # a renderer that cannot start raises its own kinds, deep in OpenGL or MuJoCo
        text = f"{type(e).__module__} {type(e).__name__} {e}"
        if not any(k in text for k in ("OpenGL", "GLFW", "EGL", "opengl", "glfw", "egl", "mujoco")):
            raise
        raise CompileError(
            None, f"--video could not render: {e} (MuJoCo renders off screen with MUJOCO_GL=egl or MUJOCO_GL=osmesa)"
        ) from None
