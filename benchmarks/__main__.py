"""``python -m benchmarks``: run every benchmark and print its table."""

from . import bench_compiled, bench_peers, bench_puma, bench_stewart, bench_symbolic

if __name__ == "__main__":
    bench_puma.main()
    bench_stewart.main()
    bench_peers.main([])
    bench_compiled.main([])
    bench_symbolic.main([])
