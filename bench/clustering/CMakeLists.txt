# benchmarks land here with their module
