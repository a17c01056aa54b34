"""What trains a behavior tree (torch): the soft semantics of a derivation graph
(:mod:`.soft`), PPO over ω and θ (:mod:`.ppo`), extraction (:mod:`.extract`),
fine-tuning (:mod:`.finetune`), polishing (:mod:`.polish`), pruning (:mod:`.prune`), and
the pipeline that runs them in order on runtime formats — a derivation graph and a task
in, a scored tree out (:mod:`.pipeline`).  Every setting lives in :mod:`.config`, which
is torch-free so that checking a file needs no training code; this package's
``__init__`` imports nothing for the same reason."""
