"""btc's runtime: the program formats btc executes (expressions, node instances, trees,
derivation graphs, tasks) and what executes them.  It imports nothing of the compiler,
so a compiled program can run without it."""
