"""Speed of the closed loop: 5 000 control steps on the native engine and on MuJoCo, and their ratio
(see passivearm.bench).

Run: ``.venv/bin/python benchmarks/bench_loop.py``
"""

from passivearm.bench import report

if __name__ == "__main__":
    print("\n".join(report(["loop"])))
