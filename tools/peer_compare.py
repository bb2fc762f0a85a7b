#!/usr/bin/env python3
"""Our path tracer (or any of our integrators) against Mitsuba 3's `path` on
one scene: equal samples per pixel, equal time, and the error per region.

Each renderer is scored against ITS OWN long reference (ours:
docs/results/refs/<scene>.exr; Mitsuba's: docs/results/peers/refs/
<scene>_mitsuba.exr, made by this tool with --make-reference), so the model
differences between the two (see tools/gltf_to_mitsuba.py) do not count as
noise; ours against Mitsuba's reference, and the two references against each
other, show them. relMSE is the project's: the mean over pixels and channels
of (x - r)^2 / (r^2 + 0.01). relMSE x spp is the variance per sample.

Timing: ours from mlt's --stats (render seconds, without the program build);
Mitsuba's over mi.render + dr.eval + the numpy copy of chunks of --chunk spp,
after a warm-up chunk that JIT-compiles the kernel (the scene load is not
timed either). Both use all of this machine's cores.

Regions: one Mitsuba camera ray through every pixel centre; the first-hit
shape's glTF material name labels the pixel ('background' for no hit). With a
transmissive material in the scene, the floor pixels (nodes named *floor*)
whose Mitsuba-reference luminance is over 2x the floor's median become
'floor caustic'. Per region: relMSE x spp of each renderer and the share of
its summed relative squared error that the region holds.

Runs mode (--runs K, K >= 4): every renderer (each --ours entry, options
joined by '@' as in pt@--rr-depth@5; each --mitsuba entry, as in
path,path@rr_depth=1000) renders K independent images of --spp N (seeds
--seed..--seed+K-1; the renderers interleaved run by run, after untimed
warm-ups), and with --time-runs J >= 2, J independent --time T renders
(seeds --seed+K..--seed+K+J-1, interleaved likewise). s^2 = the unbiased
per-pixel variance across a renderer's runs; r = our reference
(docs/results/refs/<scene>.exr, or --reference; box-averaged down when its
size is an integer multiple). The headline estimates use r ONLY as the
denominator, so they are pure variance, with no model difference between the
renderers (Mitsuba's twin differs from ours by a few % in brightness) and the
same weights for both:
  equal spp:  relVar x spp = mean over pixels and channels of N s^2 / (r^2 + 0.01)
              (and from each half of the runs); predicted relMSE at T =
              relVar x spp / (samples/s x T / pixels);
  equal time: relMSE at T from the spread = mean of s^2 / (r^2 + 0.01) over
              the J time renders: the expected relMSE of ONE T-second render
              against its own renderer's truth (and from runs 1..J/2 and
              J/2+1..J alone when J >= 4), per region with its share.
Also: the relMSE and mean luminance of the K-run mean (equal spp) and of each
time render against r (these also hold r's own noise and, for Mitsuba, the
model difference), spp reached and samples/s (ours: --stats seconds and
samples; Mitsuba: the timed chunks; with --spp 0 the renderers' samples/s
come from the time runs), and, last, the same estimates with the runs' own
mean m as the denominator: a pixel's term is then at most N x K (s^2 <= K m^2
for values >= 0), so where fireflies dominate they are far below the true
variance (biased low) and grow with N and K. Where ours samples by
quasi-random points (kernels/integrators/sampler.h SAMPLER_SOBOL) and
Mitsuba's twin by its independent sampler, ours gains more than 1/spp as spp
grows, so a variance per sample measured at small N overstates ours at large
spp: the time runs show it. Writes --out/<scene>_runs.md and .json, headed by
the command, the renderers' versions, the machine and the date.

Usage:
  python3 tools/peer_compare.py scenes/cornell.gltf [--spp 64] [--time 30] [--ours pt,bdpt]
  python3 tools/peer_compare.py scenes/caustic.gltf --width 64 --height 64 --spp 4 --runs 4 --time 5 \\
      --time-runs 2 --ours pt,pt@--rr-depth@5 --mitsuba path,path@rr_depth=1000 --out /tmp/peers
  python3 tools/peer_compare.py scenes/caustic.gltf --width 64 --height 64 --spp 0 --runs 4 --time 3 --time-runs 4
  python3 tools/peer_compare.py scenes/caustic.gltf --make-reference 8192 --spp 0 --time 0   # reference only
  python3 tools/peer_compare.py scenes/cornell.gltf --spp 8 --time 0 \\
      --mitsuba-reference /tmp/cornell_mitsuba.exr --out /tmp/peers --extra '--rr-depth 5'
Writes --out/<scene>.md and .json (and <scene>.png: ours | Mitsuba at equal
spp over our reference | Mitsuba's reference); the renders go to a temporary
folder (or --work DIR, kept).
"""
import argparse
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gltf_to_mitsuba as g2m  # noqa: E402  (sets up numpy, mitsuba and its variant)

np, mi, dr = g2m.np, g2m.mi, g2m.dr
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LUM = np.array([0.2126, 0.7152, 0.0722])


def rel(path):
    """path relative to the repository if inside it, else absolute."""
    a = os.path.abspath(path)
    return os.path.relpath(a, ROOT) if a.startswith(ROOT + os.sep) else a


def log(*a):
    print(*a, file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- metrics

def rel_err(x, r):
    """Per-pixel relative squared error, mean over channels."""
    x, r = x.astype(np.float64), r.astype(np.float64)
    return ((x - r) ** 2 / (r * r + 0.01)).mean(axis=2)


def relmse(x, r):
    return float(rel_err(x, r).mean())


def mean_lum(x):
    return float((x.astype(np.float64) @ LUM).mean())


def pct(a, b):
    return 100.0 * (a / b - 1.0) if b else float('nan')


# ----------------------------------------------------------------------------- ours

def run_ours(args, integ, work, spp=None, seconds=None, seed=1, opts=(), tag=None, binary=None):
    """One render of ours; opts are extra options for this entry (after --extra's); binary: another mlt."""
    tag = tag or (f'{integ}_spp{spp}' if spp else f'{integ}_t{seconds:g}')
    exr, stats = os.path.join(work, f'ours_{tag}.exr'), os.path.join(work, f'ours_{tag}.json')
    cmd = [binary or args.mlt, 'render', args.scene, '--integrator', integ, '--width', str(args.width), '--height',
           str(args.height), '--max-depth', str(args.max_depth), '--seed', str(seed), '--quiet', '--stats', stats,
           '-o', exr]
    cmd += ['--spp', str(spp)] if spp else ['--time', str(seconds)]
    cmd += shlex.split(args.extra) + list(opts)
    log(' '.join(cmd))
    t0 = time.time()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.time() - t0
    with open(stats) as f:
        st = json.load(f)
    secs, samples = float(st['seconds']), float(st['samples'])
    return g2m.read_exr(exr), {'seconds': secs, 'samples': samples, 'samples_per_s': samples / secs if secs > 0 else 0,
                               'spp': samples / (args.width * args.height), 'process_wall_s': wall,
                               'command': ' '.join(shlex.quote(c) for c in cmd)}


# ----------------------------------------------------------------------------- Mitsuba

class Mitsuba:
    def __init__(self, args):
        t0 = time.time()
        self.args = args
        self.scene, self.info = g2m.load_scene(args.scene, args.width, args.height, args.max_depth, args.chunk,
                                               args.mitsuba_integrator, 'box', 0, args.mitsuba_rr_depth,
                                               return_info=True)
        for w in self.info['warnings']:
            log('mitsuba twin warning:', w)
        self.load_s = time.time() - t0
        self.warm = set()

    def _chunk(self, spp, seed, integrator=None):
        key = (id(integrator), spp)
        if key not in self.warm:  # JIT-compile this chunk size outside any timing
            g2m.render(self.scene, spp, seed=0xFFFFFF - spp, integrator=integrator)
            self.warm.add(key)
        t0 = time.time()
        img = g2m.render(self.scene, spp, seed=seed, integrator=integrator)
        return img, time.time() - t0

    def chunk_sizes(self, spp):
        chunk = self.args.chunk
        return [chunk] * (spp // chunk) + ([spp % chunk] if spp % chunk else [])

    def warm_up(self, sizes, integrator=None):
        for s in set(sizes):
            key = (id(integrator), s)
            if key not in self.warm:
                g2m.render(self.scene, s, seed=0xFFFFFF - s, integrator=integrator)
                self.warm.add(key)

    def render_spp(self, spp, seed0, integrator=None):
        """(mean image, render seconds) of spp samples in chunks of --chunk."""
        sizes = self.chunk_sizes(spp)
        acc, secs = np.zeros((self.args.height, self.args.width, 3)), 0.0
        for i, s in enumerate(sizes):
            img, t = self._chunk(s, seed0 + i, integrator)
            acc += img.astype(np.float64) * s
            secs += t
        return (acc / spp).astype(np.float32), secs

    def render_time(self, seconds, seed0, integrator=None):
        """Chunks until `seconds` of render time (a chunk is not started if it
        would end more than half a chunk past the budget): (image, s, spp)."""
        chunk = self.args.chunk
        acc, secs, spp, last, i = np.zeros((self.args.height, self.args.width, 3)), 0.0, 0, 0.0, 0
        while spp == 0 or secs + 0.5 * last < seconds:
            img, last = self._chunk(chunk, seed0 + i, integrator)
            acc += img.astype(np.float64) * chunk
            secs += last
            spp += chunk
            i += 1
        return (acc / spp).astype(np.float32), secs, spp

    def labels(self):
        """Per-pixel first-hit shape ids ('' for no hit)."""
        W, H = self.args.width, self.args.height
        y, x = np.mgrid[0:H, 0:W]
        u = mi.Point2f(((x.ravel() + 0.5) / W).astype(np.float32), ((y.ravel() + 0.5) / H).astype(np.float32))
        sensor = self.scene.sensors()[0]
        ray, _ = sensor.sample_ray(0.0, 0.5, u, mi.Point2f(0.5, 0.5))
        si = self.scene.ray_intersect(ray)
        hit = np.array(dr.reinterpret_array(mi.UInt32, si.shape)).astype(np.int64)
        valid = np.array(si.is_valid()).astype(bool)
        shape_ids = np.array(dr.reinterpret_array(mi.UInt32, self.scene.shapes_dr())).astype(np.int64)
        names = {int(k): s.id() for k, s in zip(shape_ids, self.scene.shapes())}
        out = np.array([names.get(int(h), '') if v else '' for h, v in zip(hit, valid)], dtype=object)
        return out.reshape(H, W)


def make_reference(args, m):
    half = max(1, args.make_reference // 2)
    log(f'Mitsuba reference: 2 halves of {half} spp in chunks of {args.chunk}')
    halves, secs = [], 0.0
    for h in range(2):
        img, t = m.render_spp(half, seed0=(h + 1) * 10_000_000)
        halves.append(img)
        secs += t
        log(f'  half {h + 1}: {t:.1f} s')
    ref = 0.5 * (halves[0] + halves[1])
    g2m.write_exr(args.mitsuba_reference, ref)
    est = relmse(halves[0], halves[1]) / 4.0
    n = 2 * half * args.width * args.height
    txt = os.path.splitext(args.mitsuba_reference)[0] + '.txt'
    with open(txt, 'w') as f:
        f.write(f'{rel(args.scene)}: {args.width}x{args.height}, max depth {args.max_depth} (Mitsuba '
                f'max_depth {args.max_depth + 1}), Mitsuba {mi.__version__} {mi.variant()} '
                f'{args.mitsuba_integrator}, box filter, rr_depth '
                f'{args.mitsuba_rr_depth if args.mitsuba_rr_depth is not None else "5 (default)"}\n')
        f.write(f'reference {rel(args.mitsuba_reference)}: {secs:.1f} s render, {2 * half} spp '
                f'({n} samples, {n / secs:.3g} samples/s) in 2 halves of {half} spp\n')
        f.write(f'estimated remaining relMSE of the reference: {est:.3g} (relMSE(half1, half2) / 4)\n')
        f.write(f'mean luminance: {mean_lum(ref):.6g}\n')
    log(f'wrote {args.mitsuba_reference} and {txt}: estimated relMSE {est:.3g}, {n / secs:.3g} samples/s')
    return ref


def ref_noise(path):
    """The reference's own relMSE estimate from the .txt beside it, if any."""
    txt = os.path.splitext(path)[0] + '.txt'
    try:
        with open(txt) as f:
            mt = re.search(r'estimated remaining relMSE of the reference: ([0-9.eE+-]+)', f.read())
        return float(mt.group(1)) if mt else None
    except OSError:
        return None


# ----------------------------------------------------------------------------- regions

def region_map(m, mref):
    """Region label per pixel; mref (any good estimate of the image) places the
    floor caustic."""
    ids = m.labels()
    shapes = m.info['shapes']
    H, W = ids.shape
    lab = np.array([[shapes[s]['material'] if s else 'background' for s in row] for row in ids], dtype=object)
    has_glass = any(v['info']['transmission'] > 0 for v in shapes.values())
    if has_glass:
        floor = np.array([[bool(s) and 'floor' in shapes[s]['node'].lower() for s in row] for row in ids])
        if floor.any():
            L = mref.astype(np.float64) @ LUM
            caustic = floor & (L > 2.0 * np.median(L[floor]))
            lab[caustic] = 'floor caustic'
    return lab


def region_table(lab, errs):
    """{region: {'pixels', name: {'relmse', 'share'}}} for each error map in errs."""
    out = {}
    regions = sorted(set(lab.ravel()), key=lambda r: -(lab == r).sum())
    for r in regions:
        mask = lab == r
        row = {'pixels': int(mask.sum())}
        for name, e in errs.items():
            row[name] = {'relmse': float(e[mask].mean()), 'share': float(e[mask].sum() / e.sum()) if e.sum() > 0 else 0}
        out[r] = row
    return out


# ----------------------------------------------------------------------------- report

def fmt(x, p=4):
    if x is None:
        return '-'
    if isinstance(x, str):
        return x
    if x != x:
        return 'nan'
    return f'{x:.{p}g}'


def write_report(args, res, out_md):
    L = []
    stem = res['scene']
    L.append(f'# {stem}: ours against Mitsuba 3 `{args.mitsuba_integrator}`\n')
    L.append(f'`python3 tools/peer_compare.py {" ".join(shlex.quote(a) for a in sys.argv[1:])}`\n')
    L.append(f'{args.width}x{args.height}, max depth {args.max_depth} (Mitsuba max_depth {args.max_depth + 1}), box '
             f'filter; Mitsuba {res["mitsuba"]["version"]} {res["mitsuba"]["variant"]}, chunks of {args.chunk} spp. '
             f'Each renderer against its own reference: ours `{rel(args.reference)}` '
             f'(own relMSE {fmt(res["references"]["ours_noise"], 3)}), Mitsuba\'s '
             f'`{rel(args.mitsuba_reference)}` (own relMSE '
             f'{fmt(res["references"]["mitsuba_noise"], 3)}). The references against each other: relMSE '
             f'{fmt(res["references"]["relmse_between"], 3)}, mean luminance Mitsuba/ours '
             f'{res["references"]["mean_ratio_pct"]:+.2f}% (without the pixels that see an emitter: '
             f'{res["references"]["mean_ratio_non_emitter_pct"]:+.2f}%).\n')
    if res['equal_spp']:
        n = args.spp
        L.append(f'## Equal spp ({n})\n')
        L.append('| renderer | render s | samples/s | relMSE (own ref) | relMSE x spp | (relMSE - own ref\'s) x spp '
                 '| relMSE vs the other\'s ref | mean vs own ref | mean vs other ref |')
        L.append('|---|---|---|---|---|---|---|---|---|')
        for name, r in res['equal_spp'].items():
            L.append(f'| {name} | {r["seconds"]:.2f} | {r["samples_per_s"]:.3g} | {fmt(r["relmse"])} | '
                     f'{fmt(r["relmse"] * n)} | {fmt(r["relmse_less_ref_noise"] * n if r["relmse_less_ref_noise"] is not None else None)} | '
                     f'{fmt(r["relmse_other_ref"])} | {r["mean_vs_own_pct"]:+.2f}% | {r["mean_vs_other_pct"]:+.2f}% |')
        L.append('')
        L.append('relMSE less the own reference\'s estimated relMSE (its .txt) is the renderer\'s own variance term.\n')
        L.append('Timing: ours is mlt\'s own render time (--stats seconds, program build excluded); Mitsuba\'s is '
                 'mi.render + dr.eval + the copy to numpy, JIT warm-up and scene load excluded.\n')
    if res['equal_time']:
        L.append(f'## Equal time ({args.time:g} s)\n')
        L.append('| renderer | render s | spp reached | samples/s | relMSE (own ref) | relMSE x s | mean vs own ref |')
        L.append('|---|---|---|---|---|---|---|')
        for name, r in res['equal_time'].items():
            L.append(f'| {name} | {r["seconds"]:.2f} | {r["spp"]:.4g} | {r["samples_per_s"]:.3g} | {fmt(r["relmse"])} | '
                     f'{fmt(r["relmse"] * r["seconds"])} | {r["mean_vs_own_pct"]:+.2f}% |')
        L.append('')
    if res['regions']:
        names = list(res['equal_spp'].keys())
        L.append(f'## Per region (equal spp, {args.spp})\n')
        L.append('Region = the glTF material of the first surface a pixel-centre ray hits. relMSE x spp per '
                 'region; share = the region\'s part of the summed relative squared error; ref ratio = mean luminance '
                 'of Mitsuba\'s reference over ours in the region.\n')
        head = '| region | pixels | ' + ' | '.join(f'{n} relMSE x spp | {n} share' for n in names) + ' | ref ratio |'
        L.append(head)
        L.append('|' + '---|' * (3 + 2 * len(names)))
        for r, row in res['regions'].items():
            cells = ' | '.join(f'{fmt(row[n]["relmse"] * args.spp)} | {100 * row[n]["share"]:.1f}%' for n in names)
            L.append(f'| {r} | {row["pixels"]} | {cells} | {fmt(row["ref_ratio"], 4)} |')
        L.append('')
    L.append('## Mean luminance\n')
    L.append('"w/o emitters": the mean over the pixels whose centre ray does not hit an emitter (most of the mean '
             'is the lamp seen directly).\n')
    L.append('| image | mean luminance | vs ours ref | vs Mitsuba ref | w/o emitters | vs ours ref | vs Mitsuba ref |')
    L.append('|---|---|---|---|---|---|---|')
    for name, v in res['mean_luminance'].items():
        L.append(f'| {name} | {v["mean"]:.5g} | {v["vs_ours_ref_pct"]:+.2f}% | {v["vs_mitsuba_ref_pct"]:+.2f}% | '
                 f'{v["non_emitter_mean"]:.5g} | {v["non_emitter_vs_ours_ref_pct"]:+.2f}% | '
                 f'{v["non_emitter_vs_mitsuba_ref_pct"]:+.2f}% |')
    L.append('')
    if res.get('png'):
        L.append(f'![ours | Mitsuba at {args.spp} spp, over our reference | Mitsuba\'s reference]({res["png"]})\n')
    with open(out_md, 'w') as f:
        f.write('\n'.join(L))
    return '\n'.join(L)


# ----------------------------------------------------------------------------- reference-free mode (--runs K)

def slug(name):
    return re.sub(r'[^A-Za-z0-9]+', '_', name).strip('_')


def parse_value(v):
    for t in (int, float):
        try:
            return t(v)
        except ValueError:
            pass
    return {'true': True, 'false': False}.get(v.lower(), v)


def ours_entries(spec):
    """'pt,bdpt,pt@--rr-depth@5,/tmp/old/mlt:pt' -> [{'name', 'integ', 'opts', 'binary'}]; BINARY: before
    an entry renders it with another build of mlt (e.g. the commit before a change)."""
    out = []
    for e in (x for x in spec.split(',') if x):
        binary, _, e = e.rpartition(':')
        parts = e.split('@')
        name = 'ours ' + ' '.join(parts) + (f' ({binary})' if binary else '')
        out.append({'kind': 'ours', 'name': name, 'integ': parts[0], 'opts': parts[1:], 'binary': binary or None})
    return out


def mitsuba_entries(spec, args):
    """'path,path@rr_depth=1000' -> [{'name', 'integrator' (mi.Integrator), 'dict'}]. Every entry gets
    max_depth = ours + 1 and --mitsuba-rr-depth (if given) unless it sets them itself."""
    out = []
    for e in (x for x in spec.split(',') if x):
        parts = e.split('@')
        d = {'type': parts[0], 'max_depth': args.max_depth + 1}
        if args.mitsuba_rr_depth is not None:
            d['rr_depth'] = args.mitsuba_rr_depth
        for kv in parts[1:]:
            k, _, v = kv.partition('=')
            d[k] = parse_value(v)
        out.append({'kind': 'mitsuba', 'name': 'mitsuba ' + ' '.join(parts), 'dict': d,
                    'integrator': mi.load_dict(d)})
    return out


def downsample(img, H, W):
    """Box-average img to H x W if its size is an integer multiple of it (a box-filtered pixel is the mean of
    the box-filtered sub-pixels it covers), else None."""
    h, w = img.shape[:2]
    if (h, w) == (H, W):
        return img.astype(np.float64)
    if h % H or w % W or h // H != w // W:
        return None
    f = h // H
    return img.astype(np.float64).reshape(H, f, W, f, -1).mean(axis=(1, 3))


def run_var_map(X, N):
    """Per-pixel N * s^2 / (m^2 + 0.01), mean over channels, from the K runs X (K x H x W x 3): the variance
    per sample in relative units, the runs' mean m standing in for the reference."""
    m = X.mean(axis=0)
    s2 = X.var(axis=0, ddof=1)
    return (N * s2 / (m * m + 0.01)).mean(axis=2)


FIREFLY = 50.0


def fireflies(X):
    """(pixel, run) pairs whose luminance is over FIREFLY x (the other runs' mean there + 0.1): rare large
    samples, the events a firefly-dominated variance is made of (its relative error ~ 1/sqrt(count))."""
    L = X @ LUM
    K, S = len(X), L.sum(axis=0)
    return int(sum((L[k] > FIREFLY * ((S - L[k]) / (K - 1) + 0.1)).sum() for k in range(K)))


def pair_relmse(Y):
    """Mean over the pairs of runs of relMSE(A, B) / 2, the denominator the mean of all runs: each run's
    own relMSE."""
    mY = Y.mean(axis=0)
    den = mY * mY + 0.01
    vals = [float(((Y[a] - Y[b]) ** 2 / den).mean() / 2) for a in range(len(Y)) for b in range(a + 1, len(Y))]
    return float(np.mean(vals)), vals


def provenance(args):
    """The exact command, the renderers' versions, the machine and the date, for the report's header."""
    def git(*a):
        try:
            return subprocess.run(['git', '-C', ROOT, *a], capture_output=True, text=True, timeout=60).stdout
        except (OSError, subprocess.SubprocessError):
            return ''
    head = git('rev-parse', '--short', 'HEAD').strip() or 'unknown'
    st = [x for x in git('status', '--porcelain').splitlines() if x.strip()]
    modified = sum(1 for x in st if not x.startswith('??'))
    cpu = 'unknown'
    try:
        with open('/proc/cpuinfo') as f:
            cpu = next((x.split(':', 1)[1].strip() for x in f if x.startswith('model name')), cpu)
    except OSError:
        pass
    try:
        nproc = len(os.sched_getaffinity(0))
    except AttributeError:
        nproc = os.cpu_count()
    binary = {'path': os.path.abspath(args.mlt)}
    try:
        import hashlib
        with open(args.mlt, 'rb') as f:
            binary['sha256'] = hashlib.sha256(f.read()).hexdigest()[:12]
        binary['mtime'] = time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(os.path.getmtime(args.mlt)))
    except OSError:
        pass
    cwd = os.getcwd()
    cmd = ' '.join(shlex.quote(a) for a in [os.path.basename(sys.executable) or 'python3'] + sys.argv)
    return {'command': cmd, 'cwd': cwd,
            'git_head': head, 'git_dirty': bool(st), 'git_modified': modified, 'git_untracked': len(st) - modified,
            'mlt_binary': binary, 'mitsuba_version': mi.__version__, 'mitsuba_variant': mi.variant(),
            'nproc': nproc, 'cpu': cpu, 'host': os.uname().nodename, 'kernel': os.uname().release,
            'date': time.strftime('%Y-%m-%d %H:%M:%S %Z')}


def spread_map(Y, den):
    """Per-pixel s^2 / den, mean over channels; s^2 the unbiased variance across the runs Y (J x H x W x 3):
    the expected relative squared error of ONE run against its renderer's expectation."""
    return (Y.var(axis=0, ddof=1) / den).mean(axis=2)


def share(e, mask):
    return float(e[mask].sum() / e.sum()) if e.sum() > 0 else 0.0


def top10(e):
    t = np.sort(e.ravel())[::-1]
    return float(t[:10].sum() / t.sum()) if t.sum() > 0 else 0.0


def runs_mode(args, m, stem):
    K, N, J, T = args.runs, args.spp, args.time_runs, args.time
    if N < 0:
        sys.exit('--spp must be >= 0')
    if N and K < 4:
        sys.exit('--runs needs K >= 4 (the halves need 2 runs each)')
    if not N and not J:
        sys.exit('--spp 0 skips the equal-spp runs: give --time-runs J >= 2 (and --time T)')
    if J == 1:
        sys.exit('--time-runs needs J >= 2 (the spread needs 2 runs)')
    if J and not T:
        sys.exit('--time-runs needs --time T > 0')
    KE = K if N else 0  # equal-spp runs actually rendered
    W, H = args.width, args.height
    P = W * H
    mits = args.mitsuba or args.mitsuba_integrator
    rends = ours_entries(args.ours) + (mitsuba_entries(mits, args) if mits != 'none' else [])
    names = [r['name'] for r in rends]
    if len(set(names)) != len(names):
        sys.exit(f'renderer names repeat: {names}')
    work = args.work or tempfile.mkdtemp(prefix='peer_runs_')
    os.makedirs(work, exist_ok=True)
    res = {'scene': stem, 'mode': 'runs', 'settings': dict(vars(args)), 'argv': sys.argv[1:],
           'provenance': provenance(args),
           'mitsuba': {'version': mi.__version__, 'variant': mi.variant(), 'load_s': m.load_s},
           'equal_spp': {'spp': N, 'runs': KE, 'seeds': [args.seed, args.seed + KE - 1]} if KE else None,
           'time_runs': {'seconds': T, 'runs': J, 'seeds': [args.seed + K, args.seed + K + J - 1]} if J else None,
           'renderers': {}, 'regions': {}, 'regions_time': {}, 'reference': None,
           'work': work if args.work else None}

    # Our long reference, box-averaged to this size: the denominator of the headline estimates (pure variance, no
    # model difference between the renderers in it), the bias check, and where the floor caustic is.
    ref = ref_var = None
    if os.path.exists(args.reference):
        full = g2m.read_exr(args.reference)
        ref = downsample(full, H, W)
        if ref is None:
            log(f'{args.reference}: not an integer multiple of {W}x{H}; no reference-denominator estimates')
        else:
            vpath = os.path.splitext(args.reference)[0] + '_var.exr'
            if os.path.exists(vpath):
                vfull = g2m.read_exr(vpath)
                v = downsample(vfull, H, W)
                if v is not None:
                    f = vfull.shape[0] // H
                    ref_var = v / (f * f)  # the variance of a mean of f*f independent sub-pixels
            rden = ref * ref + 0.01
            noise = float((ref_var / rden).mean()) if ref_var is not None else None
            res['reference'] = {'path': rel(args.reference), 'downsampled_from': list(full.shape[:2]),
                                'own_relmse': noise, 'mean_luminance': mean_lum(ref)}
    else:
        log(f'no reference {args.reference}: only the own-mean (biased) estimates')
    rnoise = (res['reference'] or {}).get('own_relmse') or 0.0

    try:
        # Warm-ups, untimed: ours once at 1 spp (kernel caches, page cache); Mitsuba's JIT for every chunk size.
        for r in rends:
            if r['kind'] == 'ours':
                run_ours(args, r['integ'], work, spp=1, seed=0x7FFFFFF, opts=r['opts'], tag=slug(r['name']) + '_warm',
                         binary=r['binary'])
            else:
                m.warm_up(m.chunk_sizes(N) + ([args.chunk] if J else []), r['integrator'])
        imgs = {n: [] for n in names}
        runs = {n: [] for n in names}
        timed = {n: [] for n in names}
        timed_imgs = {n: [] for n in names}
        devices = {}

        def one(r, seed, spp=None, seconds=None):
            tag = f'{slug(r["name"])}_' + (f'spp{spp}' if spp else f't{seconds:g}') + f'_s{seed}'
            if r['kind'] == 'ours':
                img, st = run_ours(args, r['integ'], work, spp=spp, seconds=seconds, seed=seed, opts=r['opts'], tag=tag,
                                   binary=r['binary'])
                try:
                    with open(os.path.join(work, f'ours_{tag}.json')) as f:
                        devices[r['name']] = ', '.join(d.get('name', '?') for d in json.load(f).get('device_stats', []))
                except (OSError, ValueError):
                    pass
                return img.astype(np.float64), {'seed': seed, 'seconds': st['seconds'], 'samples': st['samples'],
                                                'spp': st['spp'], 'process_wall_s': st['process_wall_s'],
                                                'command': st['command']}
            seed0 = seed * 100_000
            if spp:
                img, secs = m.render_spp(spp, seed0, r['integrator'])
            else:
                img, secs, spp = m.render_time(seconds, seed0, r['integrator'])
            g2m.write_exr(os.path.join(work, f'{tag}.exr'), img)
            log(f'{r["name"]} seed {seed}: {spp} spp, {secs:.3f} s')
            return img.astype(np.float64), {'seed': seed, 'seconds': secs, 'samples': float(spp * P), 'spp': spp}

        # Equal spp, interleaved: run k of every renderer, then run k + 1.
        for k in range(KE):
            for r in rends:
                img, st = one(r, args.seed + k, spp=N)
                imgs[r['name']].append(img)
                runs[r['name']].append(st)
        # Equal time, interleaved likewise; seeds after --runs' whether or not those were rendered.
        for j in range(J):
            for r in rends:
                img, st = one(r, args.seed + K + j, seconds=T)
                timed_imgs[r['name']].append(img)
                timed[r['name']].append(st)
        res['ours_devices'] = devices

        pooled = np.mean([np.mean(imgs[n] + timed_imgs[n], axis=0) for n in names], axis=0)
        lab = region_map(m, ref if ref is not None else pooled)

        emaps, emaps_h, emaps_ref, emaps_ref_h, tmaps, tmaps_h = {}, {}, {}, {}, {}, {}
        for r in rends:
            n = r['name']
            row = {'kind': r['kind']}
            if r['kind'] == 'mitsuba':
                row['integrator'] = r['dict']
            if KE:
                X = np.array(imgs[n])
                e = run_var_map(X, N)
                h = (run_var_map(X[:KE // 2], N), run_var_map(X[KE // 2:], N))
                emaps[n], emaps_h[n] = e, h
                secs = sum(s['seconds'] for s in runs[n])
                samples = sum(s['samples'] for s in runs[n])
                sps = samples / secs if secs > 0 else float('nan')
                eq = {'spp': N, 'runs': KE, 'seconds': secs, 'samples': samples, 'samples_per_s': sps,
                      'samples_per_s_runs': [s['samples'] / s['seconds'] for s in runs[n] if s['seconds'] > 0],
                      'relvar_spp_own_mean': float(e.mean()), 'relvar_spp_own_mean_halves': [float(x.mean()) for x in h],
                      'fireflies': fireflies(X), 'mean_luminance': mean_lum(X.mean(axis=0)), 'runs_detail': runs[n]}
                head = eq['relvar_spp_own_mean']
                if ref is not None:
                    mk = X.mean(axis=0)
                    eref = N * spread_map(X, rden)
                    eref_h = (N * spread_map(X[:KE // 2], rden), N * spread_map(X[KE // 2:], rden))
                    emaps_ref[n], emaps_ref_h[n] = eref, eref_h
                    head = float(eref.mean())
                    eq.update({'relvar_spp_ref_denominator': head,
                               'relvar_spp_ref_denominator_halves': [float(x.mean()) for x in eref_h],
                               'ref_denominator_top10_pixel_share': top10(eref),
                               'relmse_mean_vs_ref': relmse(mk, ref),
                               'expected_relmse_mean_vs_ref': head / (KE * N) + rnoise,
                               'mean_ratio_vs_ref': mean_lum(mk) / mean_lum(ref)})
                eq['headline_relvar_spp'] = head
                if T:
                    eq['predicted_spp_at_T'] = sps * T / P
                    eq['predicted_relmse_at_T'] = head / eq['predicted_spp_at_T']
                row['equal_spp'] = eq
            if J:
                Y = np.array(timed_imgs[n])
                tsecs = [s['seconds'] for s in timed[n]]
                tspp = [s['samples'] / P for s in timed[n]]
                tsamples = sum(s['samples'] for s in timed[n])
                own, pairs = pair_relmse(Y)
                t = {'runs': J, 'seconds': tsecs, 'spp': tspp, 'mean_spp': float(np.mean(tspp)),
                     'samples_per_s': tsamples / sum(tsecs) if sum(tsecs) > 0 else float('nan'),
                     'samples_per_s_runs': [s['samples'] / s['seconds'] for s in timed[n] if s['seconds'] > 0],
                     'fireflies': fireflies(Y), 'relmse_spread_own_mean': own, 'relmse_pairs_own_mean': pairs,
                     'runs_detail': timed[n]}
                if ref is not None:
                    sm = spread_map(Y, rden)
                    tmaps[n] = sm
                    t['relmse_at_T_spread'] = float(sm.mean())
                    if J >= 4:
                        hh = (spread_map(Y[:J // 2], rden), spread_map(Y[J // 2:], rden))
                        tmaps_h[n] = hh
                        t['relmse_at_T_spread_halves'] = [float(x.mean()) for x in hh]
                    t['spread_top10_pixel_share'] = top10(sm)
                    t['relmse_vs_ref'] = [relmse(y, ref) for y in Y]
                    t['relmse_vs_ref_mean'] = float(np.mean(t['relmse_vs_ref']))
                    t['mean_ratio_vs_ref'] = [mean_lum(y) / mean_lum(ref) for y in Y]
                if KE:
                    t['predicted_from_equal_spp'] = row['equal_spp']['headline_relvar_spp'] / t['mean_spp']
                row['time_runs'] = t
            row['samples_per_s'] = row['equal_spp']['samples_per_s'] if KE else row['time_runs']['samples_per_s']
            row['samples_per_s_from'] = 'equal-spp runs' if KE else 'time runs'
            res['renderers'][n] = row

        regions = sorted(set(lab.ravel()), key=lambda q: -(lab == q).sum())
        for q in regions:
            mask = lab == q
            if KE:
                rr = {'pixels': int(mask.sum())}
                for n in names:
                    e, h = emaps[n], emaps_h[n]
                    rr[n] = {'own_mean': {'relvar_spp': float(e[mask].mean()), 'share': share(e, mask),
                                          'halves': [float(x[mask].mean()) for x in h]}}
                    if n in emaps_ref:
                        er, hr = emaps_ref[n], emaps_ref_h[n]
                        rr[n]['ref_denominator'] = {'relvar_spp': float(er[mask].mean()), 'share': share(er, mask),
                                                    'halves': [float(x[mask].mean()) for x in hr]}
                res['regions'][q] = rr
            if tmaps:
                rt = {'pixels': int(mask.sum())}
                for n in names:
                    sm = tmaps[n]
                    rt[n] = {'relmse_at_T': float(sm[mask].mean()), 'share': share(sm, mask)}
                    if n in tmaps_h:
                        rt[n]['halves'] = [float(x[mask].mean()) for x in tmaps_h[n]]
                res['regions_time'][q] = rt

        os.makedirs(args.out, exist_ok=True)
        md = write_runs_report(args, res, os.path.join(args.out, f'{stem}_runs.md'))
        with open(os.path.join(args.out, f'{stem}_runs.json'), 'w') as f:
            json.dump(res, f, indent=1, default=str)
        print(md)
        log(f'wrote {os.path.join(args.out, stem)}_runs.md/.json')
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)


def write_runs_report(args, res, out_md):
    K, T = args.runs, args.time
    eqs, trs, ref = res['equal_spp'], res['time_runs'], res.get('reference')
    pv = res['provenance']
    names = list(res['renderers'].keys())
    first = names[0]
    b = pv['mlt_binary']
    dirty = (f'dirty: {pv["git_modified"]} tracked files modified, {pv["git_untracked"]} untracked'
             if pv['git_dirty'] else 'clean')
    mits = [f'`{n}` {json.dumps(r["integrator"])}' + ('' if 'rr_depth' in r['integrator'] else ' (rr_depth: its default, 5)')
            for n, r in res['renderers'].items() if r['kind'] == 'mitsuba']
    devs = '; '.join(f'{n} on {d}' for n, d in res.get('ours_devices', {}).items())
    L = [f'# {res["scene"]}: ours against Mitsuba 3, variance from independent runs\n',
         f'Command: `{pv["command"]}` (in `{pv["cwd"]}`). Ours: `{b["path"]}` (sha256 {b.get("sha256", "?")}, '
         f'built {b.get("mtime", "?")}) from a tree at git {pv["git_head"]} ({dirty}){"; " + devs if devs else ""}. '
         f'Mitsuba {pv["mitsuba_version"]} {pv["mitsuba_variant"]}: {", ".join(mits)}. Machine: {pv["nproc"]} CPUs '
         f'(nproc), {pv["cpu"]}, Linux {pv["kernel"]}, host {pv["host"]}. Date: {pv["date"]}.\n',
         f'{args.width}x{args.height}, max depth {args.max_depth} (Mitsuba max_depth {args.max_depth + 1}), box filter, '
         f'Mitsuba in chunks of {args.chunk} spp; the renderers interleaved run by run after untimed warm-ups. '
         + (f'Equal spp: {eqs["runs"]} runs of {eqs["spp"]} spp each (seeds {eqs["seeds"][0]}..{eqs["seeds"][1]}). '
            if eqs else 'Equal spp: skipped (--spp 0). ')
         + (f'Equal time: {trs["runs"]} renders of {T:g} s each (seeds {trs["seeds"][0]}..{trs["seeds"][1]}; ours '
            f'--time, Mitsuba chunks until the time is spent). ' if trs else '')
         + 'samples/s: ours from --stats (render seconds, program build excluded), Mitsuba over the timed chunks '
           '(scene load and JIT warm-up excluded).\n']
    if ref:
        L.append(f'Denominator: our reference `{ref["path"]}` ({ref["downsampled_from"][1]}x'
                 f'{ref["downsampled_from"][0]}, box-averaged to {args.width}x{args.height}; its own relMSE at this '
                 f'size {fmt(ref["own_relmse"], 3)}), r below. s^2 = the unbiased per-pixel variance across a '
                 'renderer\'s runs; the mean over pixels and channels of s^2 / (r^2 + 0.01) is pure variance (no '
                 'model difference between the renderers, no reference noise in it), with the same weights for '
                 'both renderers.\n')
    else:
        L.append(f'No usable reference (`{rel(args.reference)}`): only the own-mean estimates, biased low where '
                 'fireflies dominate.\n')

    def cell3(v, h):
        return f'{fmt(v)} ({fmt(h[0], 3)}; {fmt(h[1], 3)})' if h else fmt(v)

    rows = res['renderers']
    if eqs:
        N, KE = eqs['spp'], eqs['runs']
        L.append(f'## Equal spp: {KE} runs of {N} spp\n')
        head = ['renderer', 'samples/s', 'relVar x spp = N s^2 / (r^2 + 0.01) (all; halves)', 'top-10 share',
                'fireflies']
        if T:
            head += [f'spp in {T:g} s', f'predicted relMSE at {T:g} s']
        if ref:
            head += ['relMSE(mean of runs, r)', 'expected if unbiased', 'mean luminance / r']
        head += ['relVar x spp, own-mean denominator N s^2 / (m^2 + 0.01) (all; halves): biased low under fireflies']
        L.append('| ' + ' | '.join(head) + ' |')
        L.append('|' + '---|' * len(head))
        for n, r in rows.items():
            e = r['equal_spp']
            c = [n, f'{e["samples_per_s"]:.3g}',
                 cell3(e.get('relvar_spp_ref_denominator'), e.get('relvar_spp_ref_denominator_halves')),
                 f'{100 * e["ref_denominator_top10_pixel_share"]:.1f}%' if ref else '-', str(e['fireflies'])]
            if T:
                c += [f'{e["predicted_spp_at_T"]:.4g}', fmt(e['predicted_relmse_at_T'])]
            if ref:
                c += [fmt(e['relmse_mean_vs_ref']), fmt(e['expected_relmse_mean_vs_ref']),
                      f'{e["mean_ratio_vs_ref"]:.4f}']
            c += [cell3(e['relvar_spp_own_mean'], e['relvar_spp_own_mean_halves'])]
            L.append('| ' + ' | '.join(c) + ' |')
        L.append('')
        L.append(f'relVar x spp: the variance of one sample relative to the image (the relMSE of a 1-spp image); in '
                 f'brackets the same from runs 1..{KE // 2} and {KE // 2 + 1}..{KE} alone. top-10 share: the part of '
                 f'it in the 10 worst pixels. fireflies: (pixel, run) pairs over {FIREFLY:g}x (the other runs\' mean + '
                 '0.1) in luminance. Predicted relMSE at T = relVar x spp / (samples/s x T / pixels) (the headline '
                 'column). relMSE(mean of runs, r) against about relVar x spp / (K N) + the reference\'s own: the bias '
                 'check (Mitsuba\'s also carries the model differences, tools/gltf_to_mitsuba.py). The own-mean '
                 'column uses the runs\' own mean m as the denominator: a pixel\'s term is at most N x K, so where '
                 'fireflies dominate it is far below the true variance and grows with N and K.\n')
        L.append('samples/s of each run: ' + '; '.join(
            f'{n}: ' + ', '.join(f'{x:.3g}' for x in r['equal_spp']['samples_per_s_runs']) for n, r in rows.items())
            + '.\n')
    if trs:
        J = trs['runs']
        L.append(f'## Equal time: {J} renders of {T:g} s each\n')
        hl = 'relMSE at T from the spread = s^2 / (r^2 + 0.01)' + (
            f' (all; runs 1..{J // 2}; {J // 2 + 1}..{J})' if J >= 4 else '')
        head = ['renderer', 'render s', 'spp reached (mean; each)', 'samples/s']
        if ref:
            head += [hl, 'top-10 share']
        head += ['fireflies']
        if eqs:
            head += ['predicted from equal spp (relVar x spp / spp reached)']
        if ref:
            head += ['relMSE of each render vs r (mean)', 'mean luminance / r']
        head += ['own-mean spread s^2 / (m^2 + 0.01): biased low under fireflies']
        L.append('| ' + ' | '.join(head) + ' |')
        L.append('|' + '---|' * len(head))
        for n, r in rows.items():
            t = r['time_runs']
            c = [n, ', '.join(f'{x:.2f}' for x in t['seconds']),
                 f'{t["mean_spp"]:.4g} ({", ".join(f"{x:.4g}" for x in t["spp"])})', f'{t["samples_per_s"]:.3g}']
            if ref:
                c += [cell3(t['relmse_at_T_spread'], t.get('relmse_at_T_spread_halves')),
                      f'{100 * t["spread_top10_pixel_share"]:.1f}%']
            c += [str(t['fireflies'])]
            if eqs:
                c += [fmt(t['predicted_from_equal_spp'])]
            if ref:
                c += [', '.join(fmt(x) for x in t['relmse_vs_ref']) + f' ({fmt(t["relmse_vs_ref_mean"])})',
                      ', '.join(f'{x:.4f}' for x in t['mean_ratio_vs_ref'])]
            c += [fmt(t['relmse_spread_own_mean'])]
            L.append('| ' + ' | '.join(c) + ' |')
        L.append('')
        if ref:
            base = rows[first]['time_runs']['relmse_at_T_spread']
            rat = [f'{n}: {rows[n]["time_runs"]["relmse_at_T_spread"] / base:.3g}' for n in names[1:]
                   if base > 0]
            L.append(f'relMSE at T from the spread: the expected relMSE of ONE {T:g}-second render against its own '
                     'renderer\'s truth (so, at equal time, the ratio of two renderers\' values is the ratio of the '
                     'times they need for equal error)' + (f'; over {first}\'s: ' + ', '.join(rat) if rat else '') +
                     '. With 4 or more renders the halves (pairs for 4) show its spread. The relMSE of each render '
                     'against r also holds the reference\'s own relMSE and, for Mitsuba, the model difference.\n')
        L.append('samples/s of each render: ' + '; '.join(
            f'{n}: ' + ', '.join(f'{x:.3g}' for x in r['time_runs']['samples_per_s_runs']) for n, r in rows.items())
            + '.\n')
    cap = ('floor caustic: floor pixels over 2x the floor\'s median luminance in '
           + ('our reference' if ref else 'the pooled mean of all runs'))
    if res['regions_time']:
        L.append(f'## Per region, equal time ({T:g} s)\n')
        L.append('Region = the glTF material of the first surface a pixel-centre ray hits (' + cap + '). Cell: relMSE '
                 'at T from the spread over the region' + (' (halves)' if trs['runs'] >= 4 else '') +
                 ', its share of the renderer\'s total.\n')
        L.append('| region | pixels | ' + ' | '.join(names) + ' |')
        L.append('|' + '---|' * (2 + len(names)))
        for q, row in res['regions_time'].items():
            cells = [f'{cell3(row[n]["relmse_at_T"], row[n].get("halves"))} {100 * row[n]["share"]:.1f}%'
                     for n in names]
            L.append(f'| {q} | {row["pixels"]} | ' + ' | '.join(cells) + ' |')
        L.append('')
    if res['regions']:
        L.append(f'## Per region, equal spp ({eqs["spp"]})\n')
        L.append('Cell: relVar x spp over the region (halves) and its share of the renderer\'s total' +
                 (', reference denominator; after the bar, the own-mean one (biased low under fireflies)'
                  if ref else ', own-mean denominator (biased low under fireflies)') +
                 ('.' if res['regions_time'] else '. Region = the glTF material of the first surface a pixel-centre '
                  'ray hits (' + cap + ').') + '\n')
        L.append('| region | pixels | ' + ' | '.join(names) + ' |')
        L.append('|' + '---|' * (2 + len(names)))
        for q, row in res['regions'].items():
            cells = []
            for n in names:
                c, o = row[n], row[n]['own_mean']
                t = f'{cell3(o["relvar_spp"], o["halves"])} {100 * o["share"]:.1f}%'
                if 'ref_denominator' in c:
                    d = c['ref_denominator']
                    t = f'{cell3(d["relvar_spp"], d["halves"])} {100 * d["share"]:.1f}% \\| ' + \
                        f'{fmt(o["relvar_spp"])} {100 * o["share"]:.1f}%'
                cells.append(t)
            L.append(f'| {q} | {row["pixels"]} | ' + ' | '.join(cells) + ' |')
        L.append('')
    with open(out_md, 'w') as f:
        f.write('\n'.join(L))
    return '\n'.join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('scene')
    ap.add_argument('--spp', type=int, default=64, help='equal-spp run (0 skips it) [64]')
    ap.add_argument('--time', type=float, default=30, help='equal-time run in seconds (0 skips it) [30]')
    ap.add_argument('--seed', type=int, default=1, help='ours: K (equal spp), K+1 (equal time); Mitsuba: chunk seeds from it')
    ap.add_argument('--width', type=int, default=256)
    ap.add_argument('--height', type=int, default=256)
    ap.add_argument('--max-depth', type=int, default=64, help='ours (bounces); Mitsuba gets D+1')
    ap.add_argument('--ours', default='pt', help="comma-separated integrators of ours; with --runs an entry may "
                    "carry options joined by '@': pt,pt@--rr-depth@5 [pt]")
    ap.add_argument('--mlt', default=os.path.join(ROOT, 'build', 'mlt'))
    ap.add_argument('--reference', help="ours [docs/results/refs/<scene>.exr]")
    ap.add_argument('--mitsuba-reference', help="[docs/results/peers/refs/<scene>_mitsuba.exr]")
    ap.add_argument('--make-reference', type=int, metavar='SPP', help="render Mitsuba's reference first: 2 halves of SPP/2")
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'results', 'peers'))
    ap.add_argument('--extra', default='', help="options for our renderer, e.g. '--rr-depth 5'")
    ap.add_argument('--chunk', type=int, default=16, help="Mitsuba spp per mi.render call [16]")
    ap.add_argument('--mitsuba-integrator', default='path')
    ap.add_argument('--mitsuba-rr-depth', type=int, default=None, help="[Mitsuba's default, 5]")
    ap.add_argument('--work', help='keep the renders here instead of a temporary folder')
    ap.add_argument('--no-png', action='store_true')
    ap.add_argument('--runs', type=int, metavar='K', help='runs mode: K >= 4 independent runs of --spp each per '
                    'renderer (--spp 0: none, only --time-runs); variance from their spread')
    ap.add_argument('--time-runs', type=int, default=0, metavar='J',
                    help='with --runs: also J >= 2 independent --time renders of each; their spread gives the '
                    'relMSE of one such render [0]')
    ap.add_argument('--mitsuba', metavar='LIST', help="with --runs: Mitsuba integrators, comma-separated, options "
                    "joined by '@': path,path@rr_depth=1000, or none [--mitsuba-integrator]")
    args = ap.parse_args()
    stem = os.path.splitext(os.path.basename(args.scene))[0]
    args.reference = args.reference or os.path.join(ROOT, 'docs', 'results', 'refs', f'{stem}.exr')
    args.mitsuba_reference = args.mitsuba_reference or os.path.join(ROOT, 'docs', 'results', 'peers', 'refs',
                                                                    f'{stem}_mitsuba.exr')
    ours_list = [s for s in args.ours.split(',') if s]

    m = Mitsuba(args)
    log(f'Mitsuba scene loaded in {m.load_s:.2f} s: {len(m.info["shapes"])} shapes, materials {m.info["materials"]}')
    if args.runs:
        return runs_mode(args, m, stem)
    if args.make_reference:
        mref = make_reference(args, m)
    if not args.spp and not args.time:
        return
    if not os.path.exists(args.mitsuba_reference):
        sys.exit(f'no Mitsuba reference {args.mitsuba_reference}: make it with --make-reference SPP')
    mref = g2m.read_exr(args.mitsuba_reference)
    oref = g2m.read_exr(args.reference)
    for nm, r in (('ours', oref), ('Mitsuba', mref)):
        if r.shape[:2] != (args.height, args.width):
            sys.exit(f'{nm} reference is {r.shape[1]}x{r.shape[0]}, not {args.width}x{args.height}')

    lab = region_map(m, mref)
    seen = np.array([[bool(i) and m.info['shapes'][i]['emissive'] for i in row] for row in m.labels()])
    lum_ne = lambda x: float((x.astype(np.float64) @ LUM)[~seen].mean())  # noqa: E731  without emitter pixels

    work = args.work or tempfile.mkdtemp(prefix='peer_compare_')
    os.makedirs(work, exist_ok=True)
    refs = {'ours': oref, 'mitsuba': mref}
    res = {'scene': stem, 'settings': {k: v for k, v in vars(args).items()},
           'mitsuba': {'version': mi.__version__, 'variant': mi.variant(), 'load_s': m.load_s},
           'references': {'ours': rel(args.reference), 'mitsuba': rel(args.mitsuba_reference),
                          'ours_noise': ref_noise(args.reference), 'mitsuba_noise': ref_noise(args.mitsuba_reference),
                          'relmse_between': relmse(mref, oref), 'mean_ratio_pct': pct(mean_lum(mref), mean_lum(oref)),
                          'mean_ratio_non_emitter_pct': pct(lum_ne(mref), lum_ne(oref))},
           'equal_spp': {}, 'equal_time': {}, 'regions': {}, 'mean_luminance': {}}
    images = {}

    noise = {'ours': res['references']['ours_noise'], 'mitsuba': res['references']['mitsuba_noise']}

    def score(img, own, other):
        e = relmse(img, refs[own])
        return {'relmse': e, 'relmse_less_ref_noise': e - noise[own] if noise[own] is not None else None,
                'relmse_other_ref': relmse(img, refs[other]),
                'mean': mean_lum(img), 'mean_vs_own_pct': pct(mean_lum(img), mean_lum(refs[own])),
                'mean_vs_other_pct': pct(mean_lum(img), mean_lum(refs[other]))}

    try:
        if args.spp:
            for integ in ours_list:
                img, st = run_ours(args, integ, work, spp=args.spp, seed=args.seed)
                images[f'ours {integ} @{args.spp}spp'] = img
                res['equal_spp'][f'ours {integ}'] = {**st, **score(img, 'ours', 'mitsuba')}
            img, secs = m.render_spp(args.spp, seed0=args.seed * 1000)
            g2m.write_exr(os.path.join(work, f'mitsuba_spp{args.spp}.exr'), img)
            n = args.spp * args.width * args.height
            images[f'mitsuba @{args.spp}spp'] = img
            res['equal_spp']['mitsuba'] = {'seconds': secs, 'samples': n, 'samples_per_s': n / secs, 'spp': args.spp,
                                           **score(img, 'mitsuba', 'ours')}
            log(f'mitsuba {args.spp} spp: {secs:.2f} s ({n / secs:.3g} samples/s)')
        if args.time:
            for integ in ours_list:
                img, st = run_ours(args, integ, work, seconds=args.time, seed=args.seed + 1)
                images[f'ours {integ} @{args.time:g}s'] = img
                res['equal_time'][f'ours {integ}'] = {**st, **score(img, 'ours', 'mitsuba')}
            img, secs, spp = m.render_time(args.time, seed0=args.seed * 1000 + 500_000)
            g2m.write_exr(os.path.join(work, f'mitsuba_t{args.time:g}.exr'), img)
            n = spp * args.width * args.height
            images[f'mitsuba @{args.time:g}s'] = img
            res['equal_time']['mitsuba'] = {'seconds': secs, 'samples': n, 'samples_per_s': n / secs, 'spp': spp,
                                            **score(img, 'mitsuba', 'ours')}
            log(f'mitsuba {args.time:g} s: {secs:.2f} s, {spp} spp')

        images['ours reference'] = oref
        images['mitsuba reference'] = mref
        for name, img in images.items():
            res['mean_luminance'][name] = {'mean': mean_lum(img), 'vs_ours_ref_pct': pct(mean_lum(img), mean_lum(oref)),
                                           'vs_mitsuba_ref_pct': pct(mean_lum(img), mean_lum(mref)),
                                           'non_emitter_mean': lum_ne(img),
                                           'non_emitter_vs_ours_ref_pct': pct(lum_ne(img), lum_ne(oref)),
                                           'non_emitter_vs_mitsuba_ref_pct': pct(lum_ne(img), lum_ne(mref))}

        if args.spp:
            errs = {}
            for integ in ours_list:
                errs[f'ours {integ}'] = rel_err(images[f'ours {integ} @{args.spp}spp'], oref)
            errs['mitsuba'] = rel_err(images[f'mitsuba @{args.spp}spp'], mref)
            res['regions'] = region_table(lab, errs)
            for r, row in res['regions'].items():
                mask = lab == r
                lo, lm = (oref[mask] @ LUM).mean(), (mref[mask] @ LUM).mean()
                row['ref_ratio'] = float(lm / lo) if lo > 0 else float('nan')
            os.makedirs(args.out, exist_ok=True)
            if not args.no_png:
                first = next(iter(ours_list), None)
                top = [images[f'ours {first} @{args.spp}spp']] if first else []
                top.append(images[f'mitsuba @{args.spp}spp'])
                bottom = [oref, mref][:len(top)] if len(top) == 2 else [mref]
                png = os.path.join(args.out, f'{stem}.png')
                g2m.write_png(png, np.concatenate([np.concatenate(top, axis=1), np.concatenate(bottom, axis=1)], axis=0))
                res['png'] = os.path.basename(png)
        os.makedirs(args.out, exist_ok=True)
        md = write_report(args, res, os.path.join(args.out, f'{stem}.md'))
        with open(os.path.join(args.out, f'{stem}.json'), 'w') as f:
            json.dump(res, f, indent=1, default=str)
        print(md)
        log(f'wrote {os.path.join(args.out, stem)}.md/.json' + (f' and {res["png"]}' if res.get('png') else ''))
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == '__main__':
    main()
