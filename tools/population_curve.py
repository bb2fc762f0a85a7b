#!/usr/bin/env python3
"""relMSE at a fixed time against the number of chains: runs `mlt render
--integrator pssmlt --chains N` for each N on each scene, compares every image
with the scene's reference, and writes docs/results/population.md (a table of
relMSE, mutations per chain and mutations/s) and population.png (log-log).
The same run with no --chains (the default rule) is the last row of each table.

Example (about 20 minutes):
  python3 tools/population_curve.py --scenes door,caustic --time 30 \\
      --chains 32,64,128,256,512,1024,2048,4096,16384
"""
import argparse
import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def render(args, scene, chains, stem):
    cmd = [args.mlt, 'render', os.path.join(ROOT, 'scenes', scene + '.gltf'), '--integrator', 'pssmlt',
           '--time', str(args.time), '--width', str(args.size), '--height', str(args.size),
           '--max-depth', str(args.max_depth), '--quiet', '-o', stem + '.exr', '--stats', stem + '.json']
    if chains:
        cmd += ['--chains', str(chains)]
    print(' '.join(cmd), file=sys.stderr)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    out = subprocess.run([args.mlt, 'compare', stem + '.exr', args.refs.format(scene=scene)], check=True,
                         capture_output=True, text=True).stdout
    rel = float(re.search(r'relMSE ([0-9.e+-]+)', out).group(1))
    with open(stem + '.json') as f:
        st = json.load(f)
    return {'chains': st['chains'], 'relmse': rel, 'mutations_per_chain': st['mutations_per_chain'],
            'mutations_per_second': st['mutations_per_second'], 'default': not chains}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--scenes', default='door,caustic')
    ap.add_argument('--chains', default='32,64,128,256,512,1024,2048,4096,16384')
    ap.add_argument('--time', type=float, default=30)
    ap.add_argument('--size', type=int, default=256)
    ap.add_argument('--max-depth', type=int, default=64)
    ap.add_argument('--refs', default=os.path.join(ROOT, 'docs', 'results', 'refs', '{scene}.exr'))
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'results'))
    ap.add_argument('--mlt', default=os.path.join(ROOT, 'build', 'mlt'))
    args = ap.parse_args()
    raw = os.path.join(args.out, 'raw')
    os.makedirs(raw, exist_ok=True)
    results = {}
    for scene in args.scenes.split(','):
        rows = []
        for n in [int(c) for c in args.chains.split(',')] + [0]:
            rows.append(render(args, scene, n, os.path.join(raw, 'population_%s_%s' % (scene, n or 'default'))))
        results[scene] = rows
    with open(os.path.join(raw, 'population.json'), 'w') as f:
        json.dump(results, f, indent=1)
    md = ['# PSSMLT: relMSE against the number of chains', '',
          '`python3 tools/population_curve.py --scenes %s --time %g --chains %s`' % (args.scenes, args.time, args.chains),
          '', '%dx%d, max depth %d, %g s per run, one run per row, references `docs/results/refs/`.' %
          (args.size, args.size, args.max_depth, args.time), '']
    for scene, rows in results.items():
        md += ['## ' + scene, '', '| chains | relMSE | mutations per chain | mutations/s |', '|---|---|---|---|']
        for r in rows:
            md.append('| %d%s | %.4g | %.3g | %.3g |' % (r['chains'], ' (default)' if r['default'] else '', r['relmse'],
                                                       r['mutations_per_chain'], r['mutations_per_second']))
        md.append('')
    with open(os.path.join(args.out, 'population.md'), 'w') as f:
        f.write('\n'.join(md))
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4))
        for scene, rows in results.items():
            pts = sorted((r['chains'], r['relmse']) for r in rows if not r['default'])
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], 'o-', label=scene)
            for r in rows:
                if r['default']:
                    ax.loglog([r['chains']], [r['relmse']], 'k*', markersize=12)
        ax.set_xlabel('chains')
        ax.set_ylabel('relMSE at %g s' % args.time)
        ax.set_title('PSSMLT, %dx%d, max depth %d (star: default rule)' % (args.size, args.size, args.max_depth))
        ax.legend()
        ax.grid(True, which='both', alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(args.out, 'population.png'), dpi=100)
    except ImportError:
        print('matplotlib missing: no plot (tools/install_deps.sh --tools)', file=sys.stderr)


if __name__ == '__main__':
    main()
