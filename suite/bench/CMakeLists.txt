# suite/bench: Google Benchmark binaries (BM_<Area>_<What>), JSON output.
