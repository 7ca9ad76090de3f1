#!/usr/bin/env python3
"""Writes a random grid map and a scenario file the way the MovingAI benchmark's random maps
(random512-DD-N) are made: each cell of a 512 x 512 grid blocked with probability DENSITY,
and problems in buckets of ten, bucket b holding optimal lengths in [4b, 4b + 4), up to the
longest any start reaches; the optimal lengths by Dijkstra with MovingAI's moves (8-connected,
diagonal sqrt 2, no corner cutting), written to 8 decimals. For timing the A* bench on maps
that are not in the repository:

    python3 docs/movingai_random.py SEED DENSITY OUT.map [STARTS]
    cargo bench -p planner --bench astar -- --map OUT.map

STARTS (default 40) is how many sources the Dijkstra runs from (each reaching at least half
the grid); the problems' starts are drawn among them. Pure Python: a few seconds a source.
"""
import heapq
import math
import os
import random
import sys

W = H = 512
MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


def main():
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    try:
        seed, density = int(sys.argv[1]), float(sys.argv[2])
        starts_wanted = int(sys.argv[4]) if len(sys.argv) == 5 else 40
    except ValueError as e:
        sys.exit(f"error: {e}: SEED and STARTS are integers, DENSITY a number")
    if not 0.0 <= density < 0.5 or starts_wanted < 1:
        sys.exit("error: DENSITY must be in [0, 0.5) and STARTS at least 1")
    out = sys.argv[3]
    rng = random.Random(seed)
    blocked = [[rng.random() < density for _ in range(W)] for _ in range(H)]

    def free(x, y):
        return 0 <= x < W and 0 <= y < H and not blocked[y][x]

    def dijkstra(sx, sy):
        d = [math.inf] * (W * H)
        d[sy * W + sx] = 0.0
        queue = [(0.0, sx, sy)]
        while queue:
            g, x, y = heapq.heappop(queue)
            if g > d[y * W + x]:
                continue
            for dx, dy in MOVES:
                nx, ny = x + dx, y + dy
                if not free(nx, ny):
                    continue
                if dx and dy and not (free(x + dx, y) and free(x, y + dy)):
                    continue
                ng = g + (math.sqrt(2) if dx and dy else 1.0)
                if ng < d[ny * W + nx]:
                    d[ny * W + nx] = ng
                    heapq.heappush(queue, (ng, nx, ny))
        return d

    starts, dists = [], []
    while len(starts) < starts_wanted:
        x, y = rng.randrange(W), rng.randrange(H)
        if not free(x, y):
            continue
        d = dijkstra(x, y)
        if sum(v < math.inf for v in d) < W * H // 2:
            continue
        starts.append((x, y))
        dists.append(d)
    problems = []
    bucket = 0
    while True:
        lo, hi = 4 * bucket, 4 * bucket + 4
        candidates = []
        for i, d in enumerate(dists):
            cells = [j for j, v in enumerate(d) if lo <= v < hi]
            if cells:
                candidates.append((i, cells))
        if not candidates:
            break
        for _ in range(10):
            i, cells = rng.choice(candidates)
            j = rng.choice(cells)
            problems.append((bucket, starts[i], (j % W, j // W), dists[i][j]))
        bucket += 1
    with open(out, "w") as f:
        f.write(f"type octile\nheight {H}\nwidth {W}\nmap\n")
        for y in range(H):
            f.write("".join("@" if blocked[y][x] else "." for x in range(W)) + "\n")
    name = os.path.basename(out)
    with open(out + ".scen", "w") as f:
        f.write("version 1\n")
        for b, (sx, sy), (gx, gy), length in problems:
            f.write(f"{b}\t{name}\t{W}\t{H}\t{sx}\t{sy}\t{gx}\t{gy}\t{length:.8f}\n")
    print(f"{out}: {len(problems)} problems in {bucket} buckets")


if __name__ == "__main__":
    main()
