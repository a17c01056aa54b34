"""btc, a behavior tree compiler.

The package's parts live in the repository's top-level folders: ``grammar/`` (the
language's lark grammar), ``compiler/`` (front end, lowering, extraction, backends, CLI),
``runtime/`` (what runs compiled programs) and ``stdlib/`` (the standard node library).
pyproject.toml maps them to ``btc.grammar``, ``btc.compiler``, ``btc.runtime`` and
``btc.stdlib``.
"""

__version__ = "0.1.0"
