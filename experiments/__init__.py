"""The paper's experiments, driven through the harness and the client: configs, the cells
they evaluate, the staged pipeline and its replicates over seeds, the few-shot adaptation
loop, the report, and the `biadapt experiment` / `biadapt adapt` commands.

Imports biadapt, client and sim_harness (never torch: models are reached through a local
server, training through `biadapt` subprocesses).  Import order has no circle:
adaptation <- cells <- config <- report <- pipeline <- replicates <- cli.
"""
