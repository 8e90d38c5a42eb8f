# algos: nn, sac, planners, online.
add_subdirectory(nn)
add_subdirectory(sac)
add_subdirectory(planners)
add_subdirectory(online)
