"""Campaign throughput: episodes per second of a campaign vs the same number of lone sessions.

Records one campaign of EPISODES episodes (`phri record --episodes K`: one learner object carried
from episode to episode, one MCAP + steps table per episode) and, in the same run, K lone
sessions of the same task, learner and duration, both on one process (``--jobs 1``), and prints
the episodes per second of each. The baseline is the lone-session recorder, so the last line's
ratio is what carrying a learner over episodes costs or saves (target: >= 0.9, no slower than
lone sessions by more than 10 %).

Run: python benchmarks/campaign_speed.py [task] [learner] [episodes] [duration_s]
(defaults: reach gp-q 8 4.0)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.record import record_dataset

TARGET = 0.9


def timed(config: RecordConfig, out: Path) -> float:
    start = time.perf_counter()
    result = record_dataset([config], out)
    elapsed = time.perf_counter() - start
    assert len(result.session_ids) == config.sessions * config.episodes
    return elapsed


def main() -> None:
    args = sys.argv[1:]
    task = args[0] if args else "reach"
    learner = args[1] if len(args) > 1 else "gp-q"
    episodes = int(args[2]) if len(args) > 2 else 8
    duration = float(args[3]) if len(args) > 3 else 4.0
    common = {"task": task, "learner": learner, "human": "rational", "duration_s": duration}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        timed(RecordConfig(**common, sessions=1), root / "warmup")  # type: ignore[arg-type]
        lone = timed(RecordConfig(**common, sessions=episodes), root / "lone")  # type: ignore[arg-type]
        campaign = timed(
            RecordConfig(**common, sessions=1, episodes=episodes),  # type: ignore[arg-type]
            root / "campaign",
        )
    lone_rate, campaign_rate = episodes / lone, episodes / campaign
    print(f"{task}/{learner}: {episodes} episodes of {duration:g} s each, one process")
    print(f"lone sessions : {lone:7.2f} s  ({lone_rate:.2f} episodes/s)")
    print(f"one campaign  : {campaign:7.2f} s  ({campaign_rate:.2f} episodes/s)")
    ratio = campaign_rate / lone_rate
    verdict = "PASS" if ratio >= TARGET else "FAIL"
    print(f"ratio campaign / lone episodes/s = {ratio:.2f} (target >= {TARGET}: {verdict})")


if __name__ == "__main__":
    main()
