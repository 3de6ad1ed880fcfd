# Benchmarks: small programs over fixed inputs, one uniform line per case.
