"""Times requests from send to answer, as a client sees them: STATUS, and HOLD (a command
the loop takes and answers once its cycle's snapshot is in). Prints percentiles in ms.

    python examples/round_trip.py --prefix steady --count 500
"""

import argparse
import time

import steady


def percentiles(samples_ms):
    ordered = sorted(samples_ms)

    def at(p):
        return ordered[min(len(ordered) - 1, int(p * len(ordered)))]

    return f"p50 {at(0.50):.2f}  p90 {at(0.90):.2f}  p99 {at(0.99):.2f}  max {ordered[-1]:.2f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=steady.DEFAULT_PREFIX)
    parser.add_argument("--count", type=int, default=500)
    args = parser.parse_args()
    with steady.connect(args.prefix) as arm:
        for name, ask in (("status", arm.status), ("hold", arm.hold)):
            ask()
            samples = []
            for _ in range(args.count):
                since = time.perf_counter()
                ask()
                samples.append((time.perf_counter() - since) * 1e3)
                time.sleep(0.005)  # 200 requests/s: under the daemon's rate limit
            print(f"{name:6} {len(samples)} requests: {percentiles(samples)}")


if __name__ == "__main__":
    main()
