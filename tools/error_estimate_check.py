#!/usr/bin/env python3
"""How well the renderer's own relMSE estimate (two half-images, no reference;
`est_relmse` in --log rows) follows the true relMSE against a long reference,
over a run: for each scene and integrator, the ratio estimate / (relMSE less
the reference's own noise) at every logged second from --from on, as its
minimum, median and maximum.

    python3 tools/error_estimate_check.py [--time 30] [--scenes cornell,caustic,door] [--integrators pt,bdpt]

The references are docs/results/refs/SCENE.exr (256x256, max depth 64) and
their per-pixel variances SCENE_var.exr, which give the noise they add
(`mlt compare --variance`'s figure, subtracted here from every row).
"""
import argparse
import csv
import os
import re
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MLT = os.path.join(ROOT, 'build', 'mlt')


def reference_noise(ref, var):
    # `mlt compare REF REF --variance VAR`: relMSE 0 less the reference's share leaves -share.
    out = subprocess.run([MLT, 'compare', ref, ref, '--variance', var], capture_output=True, text=True, check=True).stdout
    m = re.search(r'the reference adds ([0-9.eE+-]+)', out)
    return float(m.group(1)) if m else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--time', type=float, default=30)
    ap.add_argument('--from', dest='start', type=float, default=5, help='first second compared')
    ap.add_argument('--scenes', default='cornell,caustic,door')
    ap.add_argument('--integrators', default='pt,bdpt')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--sampler', default='', help='pt, bdpt: sobol (the default) or independent')
    ap.add_argument('--out', default='/tmp/error_estimate_check')
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    print(f'{args.time:g} s, 256x256, max depth 64, seed {args.seed}; ratio = est_relmse / (relMSE - reference noise), '
          f'rows from {args.start:g} s, sampler {args.sampler or "sobol"}')
    print('| scene | integrator | reference noise | relMSE at the end | estimate at the end | ratio min | median | max |')
    print('|---|---|---|---|---|---|---|---|')
    worst = 1.0
    for scene in args.scenes.split(','):
        ref = os.path.join(ROOT, 'docs', 'results', 'refs', scene + '.exr')
        var = os.path.join(ROOT, 'docs', 'results', 'refs', scene + '_var.exr')
        noise = reference_noise(ref, var) if os.path.exists(var) else 0.0
        for integ in args.integrators.split(','):
            stem = os.path.join(args.out, f'{scene}_{integ}')
            cmd = [MLT, 'render', os.path.join(ROOT, 'scenes', scene + '.gltf'), '--integrator', integ, '--width', '256',
                   '--height', '256', '--time', str(args.time), '--seed', str(args.seed), '--quiet', '--reference', ref,
                   '--log-every', '1', '--log', stem + '.csv', '-o', stem + '.exr'] + (['--sampler', args.sampler] if args.sampler else [])
            subprocess.run(cmd, capture_output=True, text=True, check=True)
            with open(stem + '.csv') as f:
                rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
            ratios = [r['est_relmse'] / (r['relmse'] - noise) for r in rows
                      if r['seconds'] >= args.start and r['est_relmse'] == r['est_relmse'] and r['relmse'] > noise]
            if not ratios:
                print(f'| {scene} | {integ} | {noise:.3g} | no rows with an estimate |')
                continue
            last = rows[-1]
            worst = max(worst, max(ratios), 1 / min(ratios))
            print(f'| {scene} | {integ} | {noise:.3g} | {last["relmse"] - noise:.4g} | {last["est_relmse"]:.4g} | '
                  f'{min(ratios):.2f} | {statistics.median(ratios):.2f} | {max(ratios):.2f} |')
    print(f'worst factor off: {worst:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
