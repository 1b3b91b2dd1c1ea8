#!/usr/bin/env python3
"""Two builds' terrain on the real flights, side by side in one run.

For each flight, `aeroasis replay` of the BEFORE and the AFTER build one after the other (all
products, as bench/perception_mosaic runs it), each under nice 15; prints per build the replay's
CPU time (user + system, from wait4), the terrain's thread CPU per frame (median, max, total over
the frames, and after the last frame: the bundle adjustment, the filter, the grid and the files),
the whole perception's median per frame, and the cloud and grid (points, tracks, reprojection RMS,
elevation and height-above-ground percentiles, cells); then the AFTER grid against the BEFORE one
(each AFTER cell against the BEFORE cell at its centre).

Usage: terrain_side_by_side.py BEFORE_CLI AFTER_CLI FLIGHT[,FLIGHT...] [DATA_DIR] [OUT_DIR]
(defaults: ../shared/data/aerial next to the repository, a new temporary folder)
"""
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile


def replay(cli, flight_dir, out):
    p = subprocess.Popen(['nice', '-n', '15', cli, 'replay', flight_dir, '--quiet', '--overwrite',
                          '--out', out], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(p.pid, 0)
    if status != 0:
        sys.exit(f'{cli} replay {flight_dir}: exit status {status}')
    frames = [json.loads(line) for line in open(os.path.join(out, 'events.jsonl'))]
    terrain_ms = [e['terrain_ms'] for e in frames if e['type'] == 'frame']
    summary = json.load(open(os.path.join(out, 'summary.json')))
    return usage.ru_utime + usage.ru_stime, terrain_ms, summary


def grid_cells(out):
    g = json.load(open(os.path.join(out, 'terrain.json')))['grid']
    cells = {}
    for r in csv.DictReader(open(os.path.join(out, 'terrain_grid.csv'))):
        e, n = float(r['east_m']), float(r['north_m'])
        cells[cell_of(g, e, n)] = (e, n, float(r['elevation_m']))
    return g, cells


def cell_of(g, e, n):
    return (math.floor((e - g['west_m']) / g['resolution_m']),
            math.floor((g['north_m'] - n) / g['resolution_m']))


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    builds = {'before': sys.argv[1], 'after': sys.argv[2]}
    flights = sys.argv[3].split(',')
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    data = sys.argv[4] if len(sys.argv) > 4 else os.path.join(repo, '..', 'shared', 'data', 'aerial')
    root = sys.argv[5] if len(sys.argv) > 5 else tempfile.mkdtemp(prefix='terrain_side_by_side_')
    for flight in flights:
        outs = {}
        for tag, cli in builds.items():
            out = os.path.join(root, f'{tag}_{flight}')
            outs[tag] = out
            cpu_s, t, s = replay(cli, os.path.join(data, flight), out)
            c, te = s['perception_cost_ms'], s['terrain']
            el, hag = te['elevation_m'], te['height_above_altimeter_ground_m']
            print(f"{flight:15} {tag:6} replay {cpu_s:5.1f} s CPU | terrain per frame median "
                  f"{statistics.median(t):5.1f} ms, max {max(t):5.1f}; frames {sum(t) / 1e3:4.2f} s + "
                  f"after the last {c['terrain_finish'] / 1e3:4.2f} s = "
                  f"{(sum(t) + c['terrain_finish']) / 1e3:4.2f} s | perception median "
                  f"{c['median_per_frame']:5.1f} ms (navigation {c['median_navigation']:5.1f}, mosaic "
                  f"{c['median_mosaic']:3.1f}) | points {te['points']}, tracks {te['tracks']}, RMS "
                  f"{te['bundle_adjustment']['reprojection_rms_after_px']:.2f} px | elevation p5/50/95 "
                  f"{el['p5']:.1f}/{el['median']:.1f}/{el['p95']:.1f} m, above ground p5/50/95 "
                  f"{hag['p5']:.1f}/{hag['median']:.1f}/{hag['p95']:.1f} m | {te['grid']['filled_cells']} "
                  f"cells of {te['grid']['resolution_m']:.1f} m", flush=True)
        gb, before = grid_cells(outs['before'])
        _, after = grid_cells(outs['after'])
        d = sorted(abs(z - before[cell_of(gb, e, n)][2]) for e, n, z in after.values()
                   if cell_of(gb, e, n) in before)
        pick = lambda q: d[min(len(d) - 1, int(q * len(d)))] if d else float('nan')
        print(f"{flight:15} grid after against before: {len(d)} of {len(after)} cells on filled ones, "
              f"|elevation difference| median {pick(0.5):.2f} m, 90th percentile {pick(0.9):.2f} m",
              flush=True)


if __name__ == '__main__':
    main()
