"""Plots a live steady session: the tool's position against its set-point, and the
learned payload, as the daemon publishes them (about 100 Hz).

    python examples/live_plot.py --prefix steady            # a window, until closed
    python examples/live_plot.py --seconds 10 --out run.png # headless, to a file
"""

import argparse
import collections
import time

import matplotlib

import steady


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=steady.DEFAULT_PREFIX)
    parser.add_argument("--seconds", type=float, default=None, help="record this long, then plot once")
    parser.add_argument("--out", default=None, help="write the plot to this file (no window)")
    args = parser.parse_args()
    if args.out:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keep = 3000  # 30 s at 100 Hz
    t_s, error_mm, payload_g = (collections.deque(maxlen=keep) for _ in range(3))
    x_mm = [collections.deque(maxlen=keep) for _ in range(3)]
    x_d_mm = [collections.deque(maxlen=keep) for _ in range(3)]
    fig, (ax_x, ax_e, ax_p) = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
    fig.suptitle(f"steady, prefix '{args.prefix}'")

    def draw() -> None:
        for ax in (ax_x, ax_e, ax_p):
            ax.clear()
        for i, axis in enumerate("xyz"):
            ax_x.plot(t_s, x_mm[i], label=f"{axis}")
            ax_x.plot(t_s, x_d_mm[i], "--", label=f"{axis}_d")
        ax_x.set_ylabel("position [mm]")
        ax_x.legend(ncol=6, fontsize="small")
        ax_e.plot(t_s, error_mm)
        ax_e.set_ylabel("|x_d - x| [mm]")
        ax_p.plot(t_s, payload_g)
        ax_p.set_ylabel("learned payload [g]")
        ax_p.set_xlabel("time [s]")

    with steady.connect(args.prefix) as arm:
        start = None
        last_draw = time.monotonic()
        for t in arm.telemetry():
            start = t.time_ns if start is None else start
            t_s.append((t.time_ns - start) * 1e-9)
            for i in range(3):
                x_mm[i].append(t.x_m[i] * 1e3)
                x_d_mm[i].append(t.x_d_m[i] * 1e3)
            error_mm.append(sum((t.x_d_m[i] - t.x_m[i]) ** 2 for i in range(3)) ** 0.5 * 1e3)
            payload_g.append(t.payload_estimate_kg * 1e3)
            if args.seconds is not None and t_s[-1] >= args.seconds:
                break
            if args.out is None and time.monotonic() - last_draw > 0.2:
                draw()
                plt.pause(0.001)
                if not plt.get_fignums():
                    return
                last_draw = time.monotonic()
    draw()
    if args.out:
        fig.savefig(args.out, dpi=100)
        print(f"{len(t_s)} samples over {t_s[-1]:.1f} s plotted to {args.out}")
    else:
        plt.show()


if __name__ == "__main__":
    main()
