"""Trial tooling: graphs of node processes, trials, sweeps, replay, bags, results and plots."""
