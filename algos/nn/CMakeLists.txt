# algos/nn: ParamStore, layers (Forward/Backward pairs), MLP, attention + GPT block, losses,
# optimisers, parameter files. Header-only templates plus the file io.
add_library(afb_nn STATIC serialize.cc)
target_link_libraries(afb_nn PUBLIC afb_core Eigen3::Eigen)
# std::sqrt/exp without errno, so element-wise loops vectorise (results unchanged).
target_compile_options(afb_nn PUBLIC -fno-math-errno)
