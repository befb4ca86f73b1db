"""Progress of a sweep: a tqdm bar on a terminal (points done and failed, ETA, Mitsuba renders outstanding),
otherwise one line per finished point (logs and CI)."""

from __future__ import annotations

import sys


class Progress:
    """Told of each finished point and reference; ``total`` points and ``references`` renders to go."""

    def __init__(self, total: int, references: int, stream=None, enabled: bool = True):
        self.stream = stream or sys.stderr
        self.total, self.refs = total, references
        self.done = self.failed = 0
        self.enabled = enabled
        self.bar = None
        if enabled and total and self.stream.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="point", file=self.stream, dynamic_ncols=True, desc="sweep")
            self._postfix()

    def _postfix(self) -> None:
        self.bar.set_postfix_str(f"failed {self.failed}, Mitsuba renders outstanding {self.refs}")

    def reference(self, ok: bool) -> None:
        self.refs -= 1
        if self.bar is not None:
            self._postfix()

    def point(self, row: dict, label: str) -> None:
        self.done += 1
        self.failed += row["status"] != "ok"
        if self.bar is not None:
            self._postfix()
            self.bar.update(1)
        elif self.enabled:
            if row["status"] == "ok":
                mitsuba = "shared" if row["mitsuba_cached"] else f"{row['mitsuba_s']:.2f} s"
                what = f"rmse {row['rmse']:.4g}, adsref {row['adsref_s'] * 1e3:.0f} ms, Mitsuba {mitsuba}"
            else:
                what = f"error: {row['error']}"
            print(f"point {self.done}/{self.total} {row['point']} [{label}]: {what}", file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
