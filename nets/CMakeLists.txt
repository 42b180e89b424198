# LibTorch lives here only: the learned solvers, their training and benchmarks.
