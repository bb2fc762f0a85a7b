#!/usr/bin/env python3
"""Convert one of the project's glTF 2.0 scenes into a Mitsuba 3 scene, for an
independent-renderer comparison (tools/peer_compare.py). A tool-only
dependency: the renderer itself never needs Mitsuba.

Usage:
  python3 tools/gltf_to_mitsuba.py scenes/cornell.gltf -o out.exr --spp 64 \\
      --width 256 --height 256 --max-depth 64 [--seed K] [--integrator path] \\
      [--rr-depth D] [--filter box]
  (as a module)  import gltf_to_mitsuba as g2m
                 scene = g2m.load_scene('scenes/cornell.gltf', 256, 256, 64, 16)
                 d, info = g2m.scene_dict(...)   # the dict and the shape -> material map

Environment: mitsuba 3 (pip) with the llvm_ad_rgb variant. DRJIT_LIBLLVM_PATH
is set to Debian's libLLVM 19 when unset and the file exists. numpy is taken
from Debian's dist-packages when the interpreter running this has none.

What is converted:
  - Meshes: every TRIANGLES (and strip/fan) primitive becomes one mi.Mesh
    (positions, per-vertex normals when present, indices; the node's world
    matrix is applied, though the project's scenes keep geometry in world
    space), with the BSDF and emitter of its material. Shape ids are
    "<node>#<primitive>"; scene_dict's info maps them to material names.
  - Materials (metallic-roughness + KHR_materials_transmission/ior/volume/
    emissive_strength):
      transmission > 0, roughness < 0.01  -> dielectric (int_ior = ior, ext_ior 1),
                                             specular_transmittance = base colour;
                                             thin-walled (no volume / thickness 0)
                                             -> thindielectric
      transmission > 0, rough             -> roughdielectric, ggx, alpha = roughness^2
      metallic = 1                        -> conductor (smooth) / roughconductor
                                             ggx alpha = roughness^2, material 'none'
                                             (F = 1) scaled by specular_reflectance
                                             = base colour
      otherwise                           -> diffuse, reflectance = base colour
      0 < metallic < 1, 0 < transmission < 1: blendbsdf of the two by the factor.
    Opaque BSDFs are wrapped in twosided (ours shades both faces alike); the
    transmissive ones are two-sided by nature.
  - Emission: emissiveFactor x emissiveStrength -> an 'area' emitter with that
    radiance (one-sided, on the normal's side, as ours).
  - KHR_lights_punctual: point (intensity = colour x intensity), spot (also
    cutoff_angle = outer cone, beam_width = inner cone, degrees), directional
    (irradiance = colour x intensity). glTF's candela/lux are taken as W/sr
    and W/m^2 one to one, as ours does.
  - No light at all: a 'constant' emitter of radiance 1 (our default sky).
  - Camera: perspective, fov = yfov in degrees about the y axis (film aspect
    from --width/--height, as ours), to_world = look_at(translation,
    translation + R(0,0,-1), R(0,1,0)); orthographic likewise (ymag).
  - Film: hdrfilm rgb, box filter (ours) unless told; sampler independent.
  - Integrator: 'path' (or any other) with max_depth = OUR max depth + 1
    (ours counts bounces, Mitsuba path segments: 1 = emitters seen directly).
    rr_depth stays at Mitsuba's default (5) unless given; ours defaults to 3.
    Russian roulette changes noise only, not the expected image.

What the twin drops or changes against our BSDF (kernels/shared/bsdf.h, glTF
spec Appendix B):
  - Non-metal opaque: ours is (1 - F) * Lambert + F * GGX(alpha = roughness^2)
    with F Schlick's at f0 = 0.04 (ior 1.5), so even the walls at roughness 1
    have a faint rough specular layer and a diffuse term darkened by 1 - F;
    the twin is plain Lambert. The two directional albedos differ by a few
    per cent, more for dark colours (the specular layer is white) and at
    grazing angles.
  - Smooth glass: ours uses Schlick's Fresnel (with the TIR test on the
    rarer side's cosine); Mitsuba's dielectric uses the exact Fresnel
    equations. Both apply the 1/eta^2 radiance scale on refraction.
  - Conductors: ours F = Schlick(f0 = base colour); the twin has a constant
    F = base colour (no brightening toward grazing).
  - Partial metallic/transmission are blends of whole BSDFs, not the glTF
    layering; rough thin-walled transmission becomes thindielectric (smooth).
  - Spot cone falloff: ours is glTF's (smooth in cos, squared), Mitsuba's is
    linear in angle between beam_width and cutoff_angle.
  - Ignored: textures (factors only), normal maps, alpha modes,
    KHR_materials_specular, light range, volume attenuation (ours ignores it
    too).
"""
import argparse
import base64
import json
import math
import os
import struct
import sys

_LLVM = '/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1'
if 'DRJIT_LIBLLVM_PATH' not in os.environ and os.path.exists(_LLVM):
    os.environ['DRJIT_LIBLLVM_PATH'] = _LLVM

try:
    import numpy as np
except ImportError:  # a pyenv interpreter with mitsuba but without numpy: use Debian's
    sys.path.append('/usr/lib/python3/dist-packages')
    import numpy as np

import mitsuba as mi  # noqa: E402

VARIANT = 'llvm_ad_rgb'
if mi.variant() is None:
    mi.set_variant(VARIANT)
import drjit as dr  # noqa: E402,F401

DELTA_ROUGHNESS = 0.01   # kernels/shared/bsdf.h MLT_DELTA_ROUGHNESS

# ----------------------------------------------------------------------------- glTF reading

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NCOMP = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4, 'MAT2': 4, 'MAT3': 9, 'MAT4': 16}


class Gltf:
    """A parsed .gltf (embedded or external buffers) or .glb."""

    def __init__(self, path):
        self.path = path
        base = os.path.dirname(os.path.abspath(path))
        with open(path, 'rb') as f:
            raw = f.read()
        glb_bin = None
        if raw[:4] == b'glTF':
            _, _, length = struct.unpack_from('<III', raw, 0)
            off, js = 12, None
            while off < length:
                clen, ctype = struct.unpack_from('<II', raw, off)
                chunk = raw[off + 8:off + 8 + clen]
                if ctype == 0x4E4F534A:
                    js = json.loads(chunk.decode('utf-8'))
                elif ctype == 0x004E4942:
                    glb_bin = chunk
                off += 8 + clen
            self.doc = js
        else:
            self.doc = json.loads(raw.decode('utf-8'))
        self.buffers = []
        for b in self.doc.get('buffers', []):
            uri = b.get('uri')
            if uri is None:
                self.buffers.append(glb_bin)
            elif uri.startswith('data:'):
                self.buffers.append(base64.b64decode(uri.split(',', 1)[1]))
            else:
                from urllib.parse import unquote
                with open(os.path.join(base, unquote(uri)), 'rb') as f:
                    self.buffers.append(f.read())

    def accessor(self, i):
        a = self.doc['accessors'][i]
        if 'sparse' in a:
            raise ValueError(f'{self.path}: sparse accessor {i} is not supported')
        dtype = np.dtype(_COMPONENT[a['componentType']])
        n, count = _NCOMP[a['type']], a['count']
        if 'bufferView' not in a:
            return np.zeros((count, n), dtype)
        bv = self.doc['bufferViews'][a['bufferView']]
        buf = self.buffers[bv['buffer']]
        off = bv.get('byteOffset', 0) + a.get('byteOffset', 0)
        stride = bv.get('byteStride', 0) or n * dtype.itemsize
        out = np.ndarray((count, n), dtype, buffer=buf, offset=off, strides=(stride, dtype.itemsize)).copy()
        if a.get('normalized') and dtype.kind in 'iu':
            out = np.maximum(out.astype(np.float32) / np.iinfo(dtype).max, -1.0)
        return out


def _quat_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def node_matrix(node):
    if 'matrix' in node:
        return np.array(node['matrix'], dtype=np.float64).reshape(4, 4).T  # column-major
    m = np.eye(4)
    s = node.get('scale', [1, 1, 1])
    m[:3, :3] = _quat_matrix(node.get('rotation', [0, 0, 0, 1])) @ np.diag(s)
    m[:3, 3] = node.get('translation', [0, 0, 0])
    return m


def world_nodes(doc):
    """(node index, world matrix) of every node reachable from the default scene."""
    scenes = doc.get('scenes', [])
    if scenes:
        roots = scenes[doc.get('scene', 0)].get('nodes', [])
    else:
        children = {c for n in doc.get('nodes', []) for c in n.get('children', [])}
        roots = [i for i in range(len(doc.get('nodes', []))) if i not in children]
    out, stack = [], [(r, np.eye(4)) for r in reversed(roots)]
    while stack:
        i, parent = stack.pop()
        m = parent @ node_matrix(doc['nodes'][i])
        out.append((i, m))
        for c in reversed(doc['nodes'][i].get('children', [])):
            stack.append((c, m))
    return out


# ----------------------------------------------------------------------------- materials

def _rgb(c):
    return {'type': 'rgb', 'value': [float(c[0]), float(c[1]), float(c[2])]}


def material_info(doc, mi_index):
    """Our reading of a glTF material (host/scene/gltf_materials.cpp defaults)."""
    if mi_index is None or mi_index >= len(doc.get('materials', [])):
        return dict(name='(default)', base=[1, 1, 1], metallic=0.0, roughness=1.0, ior=1.5,
                    transmission=0.0, thin=True, emission=[0, 0, 0])
    g = doc['materials'][mi_index]
    pbr = g.get('pbrMetallicRoughness', {})
    ext = g.get('extensions', {})
    base = [min(max(float(v), 0.0), 1.0) for v in pbr.get('baseColorFactor', [1, 1, 1, 1])[:3]]
    strength = float(ext.get('KHR_materials_emissive_strength', {}).get('emissiveStrength', 1.0))
    emission = [max(0.0, float(v)) * max(0.0, strength) for v in g.get('emissiveFactor', [0, 0, 0])]
    ior = float(ext.get('KHR_materials_ior', {}).get('ior', 1.5))
    ior = 1e6 if ior == 0 else max(1.0, ior)
    vol = ext.get('KHR_materials_volume')
    return dict(name=g.get('name') or f'material{mi_index}', base=base,
                metallic=min(max(float(pbr.get('metallicFactor', 1.0)), 0.0), 1.0),
                roughness=min(max(float(pbr.get('roughnessFactor', 1.0)), 0.0), 1.0), ior=ior,
                transmission=min(max(float(ext.get('KHR_materials_transmission', {}).get('transmissionFactor', 0.0)), 0.0), 1.0),
                thin=not (vol is not None and float(vol.get('thicknessFactor', 0.0)) > 0.0),
                emission=emission)


def bsdf_dict(m):
    """The Mitsuba twin of our material (see the module docstring)."""
    r, alpha = m['roughness'], max(m['roughness'] ** 2, 1e-4)
    smooth = r < DELTA_ROUGHNESS
    diffuse = {'type': 'twosided', 'bsdf': {'type': 'diffuse', 'reflectance': _rgb(m['base'])}}
    if smooth:
        metal = {'type': 'twosided', 'bsdf': {'type': 'conductor', 'material': 'none', 'specular_reflectance': _rgb(m['base'])}}
    else:
        metal = {'type': 'twosided', 'bsdf': {'type': 'roughconductor', 'material': 'none', 'distribution': 'ggx',
                                              'alpha': alpha, 'specular_reflectance': _rgb(m['base'])}}
    glass = None
    if m['transmission'] > 0.0 and m['metallic'] < 1.0:
        if m['thin']:
            glass = {'type': 'thindielectric', 'int_ior': m['ior'], 'ext_ior': 1.0}
        elif smooth:
            glass = {'type': 'dielectric', 'int_ior': m['ior'], 'ext_ior': 1.0}
        else:
            glass = {'type': 'roughdielectric', 'distribution': 'ggx', 'alpha': alpha, 'int_ior': m['ior'], 'ext_ior': 1.0}
        if any(c != 1.0 for c in m['base']):
            glass['specular_transmittance'] = _rgb(m['base'])
    dielectric = diffuse
    if glass is not None:
        t = m['transmission']
        dielectric = glass if t >= 1.0 else {'type': 'blendbsdf', 'weight': t, 'bsdf_0': diffuse, 'bsdf_1': glass}
    mt = m['metallic']
    if mt >= 1.0:
        return metal
    if mt <= 0.0:
        return dielectric
    return {'type': 'blendbsdf', 'weight': mt, 'bsdf_0': dielectric, 'bsdf_1': metal}


# ----------------------------------------------------------------------------- scene

def _look_at(m):
    o = m[:3, 3]
    d = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
    u = m[:3, :3] @ np.array([0.0, 1.0, 0.0])
    d, u = d / np.linalg.norm(d), u / np.linalg.norm(u)
    return mi.ScalarTransform4f().look_at(origin=[float(x) for x in o], target=[float(x) for x in o + d],
                                          up=[float(x) for x in u])


def _make_mesh(name, pos, nrm, idx, bsdf, emitter):
    props = mi.Properties()
    props['bsdf'] = mi.load_dict(bsdf)
    if emitter is not None:
        props['emitter'] = mi.load_dict(emitter)
    mesh = mi.Mesh(name, len(pos), len(idx), props=props, has_vertex_normals=nrm is not None)
    p = mi.traverse(mesh)
    p['vertex_positions'] = dr.ravel(mi.Point3f(pos.T.astype(np.float32)))
    if nrm is not None:
        p['vertex_normals'] = dr.ravel(mi.Normal3f(nrm.T.astype(np.float32)))
    p['faces'] = dr.ravel(mi.Vector3u(idx.T.astype(np.uint32)))
    p.update()
    return mesh


def _triangles(mode, idx):
    idx = idx.reshape(-1)
    if mode == 4:
        return idx[:len(idx) // 3 * 3].reshape(-1, 3)
    if mode == 5:  # strip, alternate windings
        t = [(idx[i], idx[i + 1], idx[i + 2]) if i % 2 == 0 else (idx[i + 1], idx[i], idx[i + 2]) for i in range(len(idx) - 2)]
    elif mode == 6:  # fan
        t = [(idx[0], idx[i], idx[i + 1]) for i in range(1, len(idx) - 1)]
    else:
        return None
    return np.array(t, dtype=np.uint32).reshape(-1, 3)


def scene_dict(path, width, height, max_depth, spp, integrator='path', rfilter='box', seed=0, rr_depth=None,
               camera=None):
    """(Mitsuba scene dict, info) for the glTF file at path. max_depth is OURS
    (bounces); info has 'shapes': {shape id: {'material', 'node', 'emissive'}},
    'materials' (our readings), 'warnings', 'has_lights'."""
    g = Gltf(path)
    doc = g.doc
    warnings = []
    d = {'type': 'scene'}
    shapes = {}
    n_emitters = 0
    cam = None
    lights = doc.get('extensions', {}).get('KHR_lights_punctual', {}).get('lights', [])
    cameras_seen = []
    for ni, m in world_nodes(doc):
        node = doc['nodes'][ni]
        nname = node.get('name') or f'node{ni}'
        if 'camera' in node:
            cameras_seen.append((ni, nname, m))
        li = node.get('extensions', {}).get('KHR_lights_punctual', {}).get('light')
        if li is not None:
            L = lights[li]
            col = L.get('color', [1, 1, 1])
            I = float(L.get('intensity', 1.0))
            val = _rgb([c * I for c in col])
            o = m[:3, 3]
            dirn = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
            dirn /= np.linalg.norm(dirn)
            t = L.get('type')
            key = f'light_{nname}'
            if t == 'point':
                d[key] = {'type': 'point', 'position': [float(x) for x in o], 'intensity': val}
            elif t == 'spot':
                sp = L.get('spot', {})
                inner, outer = float(sp.get('innerConeAngle', 0.0)), float(sp.get('outerConeAngle', math.pi / 4))
                d[key] = {'type': 'spot', 'intensity': val, 'cutoff_angle': math.degrees(outer),
                          'beam_width': math.degrees(inner),
                          'to_world': mi.ScalarTransform4f().look_at(origin=[float(x) for x in o],
                                                                     target=[float(x) for x in o + dirn],
                                                                     up=_any_up(dirn))}
            elif t == 'directional':
                d[key] = {'type': 'directional', 'direction': [float(x) for x in dirn], 'irradiance': val}
            else:
                warnings.append(f'light type {t!r} skipped')
                continue
            if L.get('range'):
                warnings.append(f'{key}: range ignored (inverse-square falloff, as ours)')
            n_emitters += 1
        if 'mesh' not in node:
            continue
        mesh = doc['meshes'][node['mesh']]
        lin = m[:3, :3]
        nmat = np.linalg.inv(lin).T
        flip = np.linalg.det(lin) < 0
        for pi, prim in enumerate(mesh.get('primitives', [])):
            attrs = prim.get('attributes', {})
            if 'POSITION' not in attrs:
                continue
            pos = g.accessor(attrs['POSITION']).astype(np.float64)[:, :3]
            pos = pos @ lin.T + m[:3, 3]
            nrm = None
            if 'NORMAL' in attrs:
                nrm = g.accessor(attrs['NORMAL']).astype(np.float64)[:, :3] @ nmat.T
                ln = np.linalg.norm(nrm, axis=1, keepdims=True)
                nrm = np.where(ln > 0, nrm / np.maximum(ln, 1e-30), np.array([0.0, 0.0, 1.0]))
            idx = g.accessor(prim['indices']).reshape(-1) if 'indices' in prim else np.arange(len(pos), dtype=np.uint32)
            tri = _triangles(prim.get('mode', 4), idx.astype(np.uint32))
            if tri is None or len(tri) == 0:
                warnings.append(f'{nname} primitive {pi}: mode {prim.get("mode")} skipped (not triangles)')
                continue
            if flip:
                tri = tri[:, [0, 2, 1]]
            mat = material_info(doc, prim.get('material'))
            emitter = None
            if max(mat['emission']) > 0.0:
                emitter = {'type': 'area', 'radiance': _rgb(mat['emission'])}
                n_emitters += 1
            sid = f'{nname}#{pi}'
            d[sid] = _make_mesh(sid, pos, nrm, tri, bsdf_dict(mat), emitter)
            shapes[sid] = {'material': mat['name'], 'node': nname, 'emissive': emitter is not None, 'info': mat}
    if n_emitters == 0:
        d['sky'] = {'type': 'constant', 'radiance': _rgb([1, 1, 1])}
    # Camera: the first in the scene (or the one named / indexed by `camera`).
    pick = None
    for ni, nname, m in cameras_seen:
        c = doc['cameras'][doc['nodes'][ni]['camera']]
        if camera is None or camera in (nname, c.get('name'), str(doc['nodes'][ni]['camera'])):
            pick = (c, m)
            break
    if pick is None:
        raise ValueError(f'{path}: no camera' + (f' {camera!r}' if camera else ''))
    c, m = pick
    film = {'type': 'hdrfilm', 'width': int(width), 'height': int(height), 'pixel_format': 'rgb',
            'component_format': 'float32', 'rfilter': {'type': rfilter}}
    sampler = {'type': 'independent', 'sample_count': int(spp), 'seed': int(seed)}
    if c.get('type', 'perspective') == 'perspective':
        p = c['perspective']
        d['sensor'] = {'type': 'perspective', 'fov': math.degrees(p['yfov']), 'fov_axis': 'y',
                       'near_clip': float(p.get('znear', 0.01)), 'far_clip': float(p.get('zfar', 1e4) or 1e4),
                       'to_world': _look_at(m), 'film': film, 'sampler': sampler}
    else:
        o = c['orthographic']
        s = float(o['ymag']) * width / height  # Mitsuba's ortho spans x in [-1,1], y in [-H/W, H/W]
        d['sensor'] = {'type': 'orthographic', 'near_clip': float(o.get('znear', 0.01)),
                       'far_clip': float(o.get('zfar', 1e4)),
                       'to_world': _look_at(m) @ mi.ScalarTransform4f().scale([s, s, 1.0]), 'film': film,
                       'sampler': sampler}
    d['integrator'] = {'type': integrator, 'max_depth': int(max_depth) + 1}
    if rr_depth is not None:
        d['integrator']['rr_depth'] = int(rr_depth)
    info = {'shapes': shapes, 'warnings': warnings, 'has_lights': n_emitters > 0,
            'materials': sorted({v['material'] for v in shapes.values()})}
    return d, info


def _any_up(dirn):
    a = np.array([0.0, 1.0, 0.0]) if abs(dirn[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return [float(x) for x in a]


def load_scene(path, width, height, max_depth, spp, integrator='path', rfilter='box', seed=0, rr_depth=None,
               return_info=False):
    """mi.Scene for the glTF file (max_depth is ours: bounces); with
    return_info, (scene, info) as scene_dict gives."""
    d, info = scene_dict(path, width, height, max_depth, spp, integrator, rfilter, seed, rr_depth)
    scene = mi.load_dict(d)
    return (scene, info) if return_info else scene


# ----------------------------------------------------------------------------- images

def read_exr(path):
    """H x W x 3 float32 (RGB; alpha and other channels dropped)."""
    try:
        import OpenImageIO as oiio
        buf = oiio.ImageBuf(path)
        a = np.asarray(buf.get_pixels(oiio.FLOAT))
    except ImportError:
        a = np.array(mi.Bitmap(path), dtype=np.float32)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    return np.ascontiguousarray(a[:, :, :3], dtype=np.float32)


def write_exr(path, img):
    img = np.ascontiguousarray(img, dtype=np.float32)
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    mi.Bitmap(img, mi.Bitmap.PixelFormat.RGB).write(path)


def write_png(path, img):
    """sRGB 8-bit, clamped."""
    bmp = mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32), mi.Bitmap.PixelFormat.RGB)
    bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True).write(path)


def render(scene, spp, seed=0, integrator=None):
    """numpy H x W x 3 of one mi.render (with the scene's integrator unless
    another mi.Integrator is given)."""
    img = mi.render(scene, spp=spp, seed=seed, integrator=integrator)
    dr.eval(img)
    return np.array(img, dtype=np.float32)[:, :, :3]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('scene')
    ap.add_argument('-o', '--output', default='out.exr')
    ap.add_argument('--spp', type=int, default=16)
    ap.add_argument('--width', type=int, default=256)
    ap.add_argument('--height', type=int, default=256)
    ap.add_argument('--max-depth', type=int, default=64, help='OUR max depth (bounces); Mitsuba gets D+1')
    ap.add_argument('--rr-depth', type=int, default=None, help="Mitsuba's rr_depth [its default, 5]")
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--integrator', default='path')
    ap.add_argument('--filter', default='box')
    args = ap.parse_args()
    import time
    t0 = time.time()
    scene, info = load_scene(args.scene, args.width, args.height, args.max_depth, args.spp, args.integrator,
                             args.filter, args.seed, args.rr_depth, return_info=True)
    for w in info['warnings']:
        print('warning:', w, file=sys.stderr)
    t1 = time.time()
    img = render(scene, args.spp, args.seed)
    t2 = time.time()
    write_exr(args.output, img)
    n = args.width * args.height * args.spp
    print(f'mitsuba {args.integrator}: load {t1 - t0:.2f} s, render {t2 - t1:.2f} s (JIT included), {n} samples '
          f'({n / (t2 - t1):.3g} samples/s); wrote {args.output}')


if __name__ == '__main__':
    main()
