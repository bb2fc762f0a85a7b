#!/usr/bin/env python3
"""Error against run time: runs several integrators on a scene for a time
budget with `mlt render --reference --log`, then writes a log-log plot (PNG)
of relMSE against time (one curve per integrator), a Markdown table of relMSE
at fixed times with the efficiency 1/(relMSE * time), and the run statistics.

Example:
  python3 tools/error_vs_time.py scenes/cornell.gltf --reference docs/results/refs/cornell.exr \\
      --time 60 --at 10,30,60 --out docs/results
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(mlt, scene, spec, args, stem):
    # An entry of --integrators may carry options of its own joined by '@': pmc@--pmc-paths@erpt.
    integ, *own = spec.split('@')
    csv_path, stats_path = stem + '.csv', stem + '.json'
    cmd = [mlt, 'render', scene, '--integrator', integ] + own + ['--time', str(args.time), '--reference', args.reference,
           '--log', csv_path, '--log-every', str(args.log_every), '--stats', stats_path, '--quiet',
           '--width', str(args.width), '--height', str(args.height), '--max-depth', str(args.max_depth),
           '-o', stem + '.exr'] + args.extra
    print(' '.join(cmd), file=sys.stderr)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    # A viewable copy, and the final image's mean against the reference's.
    subprocess.run(['oiiotool', stem + '.exr', '--colorconvert', 'linear', 'sRGB', '-o', stem + '.png'], check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cmp = subprocess.run([mlt, 'compare', stem + '.exr', args.reference], check=True, capture_output=True, text=True).stdout
    m = re.search(r'\(([+-][0-9.]+)%\)', cmp)
    rows = []
    with open(csv_path) as f:
        for r in csv.DictReader(f):
            rows.append({k: float(v) for k, v in r.items()})
    with open(stats_path) as f:
        stats = json.load(f)
    stats['mean_vs_reference_percent'] = float(m.group(1)) if m else float('nan')
    return rows, stats


def at_time(rows, t):
    """relMSE of the last row logged at or before t (None if none has samples)."""
    best = None
    for r in rows:
        if r['seconds'] <= t * 1.02 and r['samples'] > 0:
            best = r
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('scene')
    ap.add_argument('--reference', required=True)
    ap.add_argument('--integrators', default='pt,pssmlt,pmc',
                    help="comma-separated; an entry's own options follow it joined by '@' (pmc@--pmc-paths@erpt)")
    ap.add_argument('--time', type=float, default=100)
    ap.add_argument('--at', default='10,30,100', help='times (s) for the table')
    ap.add_argument('--log-every', type=float, default=1.0)
    ap.add_argument('--width', type=int, default=256)
    ap.add_argument('--height', type=int, default=256)
    ap.add_argument('--max-depth', type=int, default=64)
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'results'))
    ap.add_argument('--mlt', default=os.path.join(ROOT, 'build', 'mlt'))
    ap.add_argument('extra', nargs='*', help='more mlt options after --')
    args = ap.parse_args()
    name = os.path.splitext(os.path.basename(args.scene))[0]
    raw = os.path.join(args.out, 'raw')
    os.makedirs(raw, exist_ok=True)
    times = [float(t) for t in args.at.split(',')]
    results = {}
    for spec in args.integrators.split(','):
        label = spec.replace('@', ' ')
        stem = re.sub(r'[^A-Za-z0-9_.+-]+', '_', spec.replace('@--', '+').replace('@', '-'))
        results[label] = run(args.mlt, args.scene, spec, args, os.path.join(raw, f'{name}_{stem}'))

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for integ, (rows, _) in results.items():
        pts = [(r['seconds'], r['relmse']) for r in rows if r['samples'] > 0 and r['relmse'] > 0]
        if pts:
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], label=integ)
    ax.set_xlabel('time (s)')
    ax.set_ylabel('relMSE')
    ax.set_title(f'{name}: relMSE against time ({args.width}x{args.height})')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, f'{name}.png'), dpi=100)

    lines = [f'# {name}: relMSE against time', '',
             f'`{" ".join(os.path.relpath(a, ROOT) if os.path.exists(a) else a for a in sys.argv[1:])}`', '',
             f'{args.width}x{args.height}, max depth {args.max_depth}, reference `{os.path.relpath(args.reference, ROOT)}`.',
             'Efficiency is 1/(relMSE x time); higher is better.', '',
             '| integrator | ' + ' | '.join(f'relMSE @{t:g}s' for t in times) + ' | ' +
             ' | '.join(f'efficiency @{t:g}s' for t in times) + ' | samples or mutations/s | mean vs reference |',
             '|---|' + '---|' * (2 * len(times) + 2)]
    for integ, (rows, stats) in results.items():
        cells, effs = [], []
        for t in times:
            r = at_time(rows, t)
            cells.append(f'{r["relmse"]:.4g}' if r else 'n/a')
            effs.append(f'{1.0 / (r["relmse"] * r["seconds"]):.4g}' if r and r['relmse'] > 0 else 'n/a')
        rate = stats['samples'] / max(stats['seconds'], 1e-9)
        lines.append(f'| {integ} | ' + ' | '.join(cells) + ' | ' + ' | '.join(effs) +
                     f' | {rate:.3g} | {stats["mean_vs_reference_percent"]:+.2f}% |')
    best = {}
    for t in times:
        cand = [(at_time(rows, t)['relmse'], integ) for integ, (rows, _) in results.items() if at_time(rows, t)]
        if cand:
            best[t] = min(cand)[1]
    lines += ['', 'Lowest error: ' + ', '.join(f'{t:g} s: **{b}**' for t, b in best.items()), '']
    for integ, (_, stats) in results.items():
        if 'kinds' in stats:
            acc = ', '.join(f'{k["name"]} {k["acceptance"]:.3f}' for k in stats['kinds'])
            lines.append(f'- {integ}: acceptance {acc}; {stats.get("chains", "?")} chains x '
                         f'{stats.get("bytes_per_chain", "?")} bytes; longest rejection run {stats.get("longest_rejection_run", "?")}')
    with open(os.path.join(args.out, f'{name}.md'), 'w') as f:
        f.write('\n'.join(lines) + '\n')
    print('\n'.join(lines))


if __name__ == '__main__':
    main()
