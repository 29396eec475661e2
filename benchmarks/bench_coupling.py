"""Speed of the coupling law, as ratios measured in one process (see passivearm.bench).

Run: ``.venv/bin/python benchmarks/bench_coupling.py``
"""

from passivearm.bench import report

if __name__ == "__main__":
    print("\n".join(report(["coupling"])))
