# algos: nn, sac, planners, online.
