#!/usr/bin/env python3
"""Generate the renderer's test scenes as self-contained glTF 2.0 files.

Every scene is written as one .gltf file whose binary buffer is embedded as a
base64 data URI.  Units are metres, +Y is up, and all geometry is baked into
world space (mesh nodes carry no transform); only the camera node uses
translation/rotation.  Quads use flat per-face normals with their own four
vertices, and triangles are wound counter-clockwise when seen from the side
the normal points to.

Usage:
    make_scenes.py                      # all scenes into ../scenes
    make_scenes.py --scene door         # one scene
    make_scenes.py --furnace-albedo 0.8 --furnace-emission 0.25 --out f.gltf
    make_scenes.py --scene city --out build/city.gltf   # 1.2M triangles (not written by default)
"""

import argparse
import base64
import json
import math
import os
import struct
import zlib

FLOAT = 5126
UNSIGNED_INT = 5125
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
TRIANGLES = 4

WHITE_CORNELL = [0.73, 0.73, 0.73, 1.0]
RED_CORNELL = [0.63, 0.065, 0.05, 1.0]
GREEN_CORNELL = [0.14, 0.45, 0.091, 1.0]
CORNELL_CAMERA = dict(translation=[0.0, 1.0, 3.4], yfov=0.6911)

DOOR_GAP = 0.05      # free edge offset from the closed position, metres
DOOR_HOLE_X = (0.4, 1.2)
DOOR_HEIGHT = 2.0
DOOR_LIGHT = 9000.0  # lamp radiance (emissive strength)
DOOR_LIGHT_SIZE = 0.6
DOOR_LIGHT_XZ = (-0.5, -2.5)
DOOR_EYE = [-1.9, 1.6, 4.8]
DOOR_TARGET = [0.6, 0.7, 0.0]
DOOR_YFOV = 1.0
DOOR_THICKNESS = 0.04
DOOR_SUN_DIRECTION = [0.35, -1.0, 0.6]  # door_sun: the way the sunlight travels (down, toward the door)
DOOR_SUN_LUX = 450.0                      # its irradiance on a plane facing it
WALL_HALF = 0.005    # half spacing of the two dividing-wall faces


# ---------------------------------------------------------------- vectors

def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def normalize(a):
    n = math.sqrt(dot(a, a))
    return [a[0] / n, a[1] / n, a[2] / n]


def f32(x):
    """Round a Python float to the nearest float32 (what the buffer stores)."""
    return struct.unpack('<f', struct.pack('<f', x))[0]


def rotate_y(p, angle, pivot=(0.0, 0.0, 0.0)):
    """Rotate point p by angle (radians, right-handed) about a vertical axis."""
    c, s = math.cos(angle), math.sin(angle)
    x, z = p[0] - pivot[0], p[2] - pivot[2]
    return [pivot[0] + c * x + s * z, p[1], pivot[2] - s * x + c * z]


# ---------------------------------------------------------------- geometry

def axis_vector(axis, sign):
    v = [0.0, 0.0, 0.0]
    v[axis] = float(sign)
    return v


def rect_corners(axis, value, u_range, v_range):
    """Corners of an axis-aligned rectangle on the plane `axis` = value."""
    u_axis, v_axis = [a for a in range(3) if a != axis]
    corners = []
    for u, v in ((u_range[0], v_range[0]), (u_range[1], v_range[0]),
                 (u_range[1], v_range[1]), (u_range[0], v_range[1])):
        p = [0.0, 0.0, 0.0]
        p[axis], p[u_axis], p[v_axis] = value, u, v
        corners.append(p)
    return corners


class Geometry:
    """Triangle soup accumulator: positions, normals and uint32 indices."""

    def __init__(self):
        self.positions, self.normals, self.indices = [], [], []
        self.uvs = None  # optional TEXCOORD_0, one per position

    def quad(self, corners, facing=None):
        """Add a planar quad with a flat normal.

        The normal comes from the winding of `corners`; if `facing` is given
        the winding is flipped where needed so the normal points along it.
        """
        corners = [list(c) for c in corners]
        n = normalize(cross(sub(corners[1], corners[0]),
                            sub(corners[2], corners[0])))
        if facing is not None and dot(n, facing) < 0.0:
            corners.reverse()
            n = [-n[0], -n[1], -n[2]]
        base = len(self.positions)
        self.positions += corners
        self.normals += [n] * 4
        self.indices += [base, base + 1, base + 2, base, base + 2, base + 3]

    def rect(self, axis, value, facing, u_range, v_range):
        """Axis-aligned rectangle on the plane `axis` = value.

        axis is 0/1/2 for x/y/z; facing is +1 or -1 along that axis; the
        ranges cover the two remaining axes in increasing order.
        """
        self.quad(rect_corners(axis, value, u_range, v_range), axis_vector(axis, facing))

    def box(self, lo, hi, angle=0.0, pivot=(0.0, 0.0, 0.0), bottom=True):
        """Box with outward normals, rotated by angle about a vertical axis
        through pivot; bottom=False leaves out the face at y = lo[1]."""
        for axis in range(3):
            u_axis, v_axis = [a for a in range(3) if a != axis]
            for side, bound in ((-1, lo), (+1, hi)):
                if axis == 1 and side < 0 and not bottom:
                    continue
                corners = rect_corners(axis, bound[axis], (lo[u_axis], hi[u_axis]),
                                       (lo[v_axis], hi[v_axis]))
                self.quad([rotate_y(c, angle, pivot) for c in corners],
                          rotate_y(axis_vector(axis, side), angle))

    def uv_sphere(self, centre, radius, segments, rings):
        """UV sphere with smooth outward normals; no degenerate pole triangles."""
        base = len(self.positions)
        for i in range(rings + 1):
            theta = math.pi * i / rings
            for j in range(segments + 1):
                phi = 2.0 * math.pi * j / segments
                n = [math.sin(theta) * math.cos(phi), math.cos(theta),
                     math.sin(theta) * math.sin(phi)]
                self.normals.append(n)
                self.positions.append([centre[k] + radius * n[k] for k in range(3)])
        row = segments + 1
        for i in range(rings):
            for j in range(segments):
                v00 = base + i * row + j
                v01, v10, v11 = v00 + 1, v00 + row, v00 + row + 1
                if i != 0:
                    self.indices += [v00, v01, v10]
                if i != rings - 1:
                    self.indices += [v01, v11, v10]

    def heightfield(self, x_range, z_range, n, height, gradient):
        """A grid surface y = height(x, z) of n x n cells with smooth upward
        normals from the analytic gradient (dy/dx, dy/dz) = gradient(x, z)."""
        base = len(self.positions)
        for i in range(n + 1):
            z = z_range[0] + (z_range[1] - z_range[0]) * i / n
            for j in range(n + 1):
                x = x_range[0] + (x_range[1] - x_range[0]) * j / n
                gx, gz = gradient(x, z)
                self.positions.append([x, height(x, z), z])
                self.normals.append(normalize([-gx, 1.0, -gz]))
        row = n + 1
        for i in range(n):
            for j in range(n):
                v00 = base + i * row + j
                v01, v10, v11 = v00 + 1, v00 + row, v00 + row + 1
                # counter-clockwise seen from above (+y)
                self.indices += [v00, v10, v11, v00, v11, v01]


# ---------------------------------------------------------------- glTF

class Gltf:
    """Minimal glTF 2.0 document builder with a single embedded buffer."""

    def __init__(self, scene_name):
        self.doc = {
            'asset': {'version': '2.0', 'generator': 'mlt make_scenes.py'},
            'scene': 0,
            'scenes': [{'name': scene_name, 'nodes': []}],
            'nodes': [], 'meshes': [], 'materials': [], 'cameras': [],
            'accessors': [], 'bufferViews': [], 'buffers': [],
        }
        self.blob = bytearray()
        self.extensions = set()

    def _view(self, data, target):
        while len(self.blob) % 4:
            self.blob.append(0)
        self.doc['bufferViews'].append({'buffer': 0, 'byteOffset': len(self.blob),
                                        'byteLength': len(data), 'target': target})
        self.blob += data
        return len(self.doc['bufferViews']) - 1

    def _accessor(self, view, component, count, kind, **extra):
        acc = {'bufferView': view, 'byteOffset': 0, 'componentType': component,
               'count': count, 'type': kind}
        acc.update(extra)
        self.doc['accessors'].append(acc)
        return len(self.doc['accessors']) - 1

    def add_mesh(self, name, geometry, material):
        """Add a one-primitive triangle mesh; returns the mesh index."""
        pos, nrm, idx = geometry.positions, geometry.normals, geometry.indices
        assert len(pos) == len(nrm) and idx and len(idx) % 3 == 0
        pack3 = lambda vs: b''.join(struct.pack('<3f', *v) for v in vs)
        attributes = {}
        if geometry.uvs is not None:
            assert len(geometry.uvs) == len(pos)
            uv_data = b''.join(struct.pack('<2f', *t) for t in geometry.uvs)
            attributes['TEXCOORD_0'] = self._accessor(self._view(uv_data, ARRAY_BUFFER), FLOAT,
                                                      len(pos), 'VEC2')
        lo = [f32(min(p[i] for p in pos)) for i in range(3)]
        hi = [f32(max(p[i] for p in pos)) for i in range(3)]
        p_acc = self._accessor(self._view(pack3(pos), ARRAY_BUFFER), FLOAT,
                               len(pos), 'VEC3', min=lo, max=hi)
        n_acc = self._accessor(self._view(pack3(nrm), ARRAY_BUFFER), FLOAT,
                               len(nrm), 'VEC3')
        i_data = struct.pack('<%dI' % len(idx), *idx)
        i_acc = self._accessor(self._view(i_data, ELEMENT_ARRAY_BUFFER),
                               UNSIGNED_INT, len(idx), 'SCALAR')
        attributes.update({'POSITION': p_acc, 'NORMAL': n_acc})
        self.doc['meshes'].append({'name': name, 'primitives': [{
            'attributes': attributes,
            'indices': i_acc, 'material': material, 'mode': TRIANGLES}]})
        return len(self.doc['meshes']) - 1

    def add_material(self, name, base_color, metallic=0.0, roughness=1.0,
                     emissive=None, extensions=None):
        """Add a metallic-roughness material; returns the material index."""
        mat = {'name': name, 'pbrMetallicRoughness': {
            'baseColorFactor': list(base_color),
            'metallicFactor': metallic, 'roughnessFactor': roughness}}
        if emissive is not None:
            mat['emissiveFactor'] = list(emissive)
        if extensions:
            mat['extensions'] = extensions
            self.extensions.update(extensions)
        self.doc['materials'].append(mat)
        return len(self.doc['materials']) - 1

    def add_texture_png(self, png_bytes):
        """An embedded PNG image and a texture reading it; returns the texture index."""
        uri = 'data:image/png;base64,' + base64.b64encode(png_bytes).decode('ascii')
        self.doc.setdefault('images', []).append({'uri': uri})
        self.doc.setdefault('textures', []).append({'source': len(self.doc['images']) - 1})
        return len(self.doc['textures']) - 1

    def add_emitter(self, name, strength=None, color=(1.0, 1.0, 1.0)):
        """Black emissive material, optionally boosted by emissive_strength."""
        ext = None
        if strength is not None:
            ext = {'KHR_materials_emissive_strength': {'emissiveStrength': strength}}
        return self.add_material(name, [0.0, 0.0, 0.0, 1.0], emissive=color,
                                 extensions=ext)

    def add_node(self, name, mesh=None, **fields):
        """Add a root node to the scene; returns the node index."""
        node = {'name': name}
        if mesh is not None:
            node['mesh'] = mesh
        node.update(fields)
        self.doc['nodes'].append(node)
        self.doc['scenes'][0]['nodes'].append(len(self.doc['nodes']) - 1)
        return len(self.doc['nodes']) - 1

    def add_object(self, name, geometry, material):
        """Mesh plus the node that places it (at the origin)."""
        return self.add_node(name, self.add_mesh(name, geometry, material))

    def add_camera(self, translation, yfov, rotation=None):
        """Perspective camera node; glTF cameras look down their local -Z."""
        self.doc['cameras'].append({'name': 'camera', 'type': 'perspective',
                                    'perspective': {'yfov': yfov, 'aspectRatio': 1.0,
                                                    'znear': 0.01}})
        fields = {'camera': len(self.doc['cameras']) - 1,
                  'translation': list(translation)}
        if rotation is not None:
            fields['rotation'] = list(rotation)
        return self.add_node('camera', **fields)

    def add_sun(self, direction, lux):
        """A directional light (KHR_lights_punctual) travelling along `direction`
        (its node's -Z, turned there by a look-at rotation)."""
        self.extensions.add('KHR_lights_punctual')
        lights = self.doc.setdefault('extensions', {}).setdefault('KHR_lights_punctual', {'lights': []})['lights']
        lights.append({'name': 'sun', 'type': 'directional', 'color': [1.0, 1.0, 1.0], 'intensity': lux})
        rotation = look_at_quaternion([0.0, 0.0, 0.0], normalize(direction))
        return self.add_node('sun', rotation=rotation,
                             extensions={'KHR_lights_punctual': {'light': len(lights) - 1}})

    def to_json(self):
        doc = dict(self.doc)
        if self.extensions:
            doc['extensionsUsed'] = sorted(self.extensions)
        uri = ('data:application/octet-stream;base64,'
               + base64.b64encode(bytes(self.blob)).decode('ascii'))
        doc['buffers'] = [{'byteLength': len(self.blob), 'uri': uri}]
        return json.dumps(doc, indent=1)


# ---------------------------------------------------------------- scenes

def rect_geometry(*args):
    g = Geometry()
    g.rect(*args)
    return g


def open_room(gltf, colours):
    """Cornell-style room x,z in [-1,1], y in [0,2], open at z=+1.

    colours maps floor/ceiling/back/left/right to material indices.
    """
    span = (-1.0, 1.0)
    walls = [('floor', 1, 0.0, +1, span, span),
             ('ceiling', 1, 2.0, -1, span, span),
             ('back_wall', 2, -1.0, +1, span, (0.0, 2.0)),
             ('left_wall', 0, -1.0, +1, (0.0, 2.0), span),
             ('right_wall', 0, 1.0, -1, (0.0, 2.0), span)]
    for name, axis, value, facing, u, v in walls:
        gltf.add_object(name, rect_geometry(axis, value, facing, u, v), colours[name])


def ceiling_light(gltf, size, height, centre, material):
    """Square downward-facing emitter of edge `size` centred at (x, z)."""
    h = size * 0.5
    g = rect_geometry(1, height, -1, (centre[0] - h, centre[0] + h),
                      (centre[1] - h, centre[1] + h))
    gltf.add_object('light', g, material)


def cornell():
    gltf = Gltf('cornell')
    white = gltf.add_material('white', WHITE_CORNELL)
    red = gltf.add_material('red', RED_CORNELL)
    green = gltf.add_material('green', GREEN_CORNELL)
    light = gltf.add_emitter('light', strength=17.0)
    open_room(gltf, dict(floor=white, ceiling=white, back_wall=white,
                         left_wall=red, right_wall=green))
    for name, centre, size, angle in (
            ('short_box', (0.35, 0.35), (0.6, 0.6, 0.6), math.radians(-17.0)),
            ('tall_box', (-0.35, -0.3), (0.6, 1.2, 0.6), math.radians(17.0))):
        lo = [centre[0] - size[0] / 2, 0.0, centre[1] - size[2] / 2]
        hi = [centre[0] + size[0] / 2, size[1], centre[1] + size[2] / 2]
        g = Geometry()
        g.box(lo, hi, angle, pivot=(centre[0], 0.0, centre[1]), bottom=False)
        gltf.add_object(name, g, white)
    ceiling_light(gltf, 0.5, 1.98, (0.0, 0.0), light)
    gltf.add_camera(**CORNELL_CAMERA)
    return gltf


def caustic():
    gltf = Gltf('caustic')
    white = gltf.add_material('white', WHITE_CORNELL)
    glass = gltf.add_material('glass', [1.0, 1.0, 1.0, 1.0], roughness=0.0, extensions={
        'KHR_materials_transmission': {'transmissionFactor': 1.0},
        'KHR_materials_ior': {'ior': 1.5},
        'KHR_materials_volume': {'thicknessFactor': 0.8}})
    light = gltf.add_emitter('light', strength=400.0)
    open_room(gltf, dict(floor=white, ceiling=white, back_wall=white,
                         left_wall=white, right_wall=white))
    g = Geometry()
    g.uv_sphere((0.0, 0.45, 0.0), 0.4, segments=48, rings=24)
    gltf.add_object('glass_sphere', g, glass)
    ceiling_light(gltf, 0.1, 1.98, (0.0, 0.0), light)
    gltf.add_camera(**CORNELL_CAMERA)
    return gltf


def wall_with_door(z, facing, hole_x, hole_top, x_span=(-2.0, 2.0), top=2.5):
    """Wall on the plane z with a door hole touching the floor.

    Built from three trapezoids sharing the hole's corner vertices, so the
    wall has no T-junctions.
    """
    (x0, x1), (h0, h1) = x_span, hole_x
    n = axis_vector(2, facing)
    g = Geometry()
    g.quad([[x0, 0, z], [h0, 0, z], [h0, hole_top, z], [x0, top, z]], n)
    g.quad([[h1, 0, z], [x1, 0, z], [x1, top, z], [h1, hole_top, z]], n)
    g.quad([[h0, hole_top, z], [h1, hole_top, z], [x1, top, z], [x0, top, z]], n)
    return g


def closed_room(gltf, prefix, z_range, materials, skip_face, open_faces=()):
    """Room x in [-2,2], y in [0,2.5] over z_range, with inward normals.

    skip_face ('near' = the z_range[1] face, 'far' = z_range[0]) is left
    out; the dividing wall takes its place. open_faces are left out too
    (open to the sky).
    """
    xs, ys = (-2.0, 2.0), (0.0, 2.5)
    faces = [('floor', 1, ys[0], +1, xs, z_range),
             ('ceiling', 1, ys[1], -1, xs, z_range),
             ('left_wall', 0, xs[0], +1, ys, z_range),
             ('right_wall', 0, xs[1], -1, ys, z_range),
             ('far', 2, z_range[0], +1, xs, ys),
             ('near', 2, z_range[1], -1, xs, ys)]
    for name, axis, value, facing, u, v in faces:
        if name == skip_face or name in open_faces:
            continue
        label = {'far': 'back_wall', 'near': 'front_wall'}.get(name, name)
        gltf.add_object(prefix + label, rect_geometry(axis, value, facing, u, v),
                        materials.get(name, materials['default']))


def look_at_quaternion(eye, target, up=(0.0, 1.0, 0.0)):
    """Unit quaternion (x, y, z, w) turning a glTF camera (looking down -Z,
    +Y up) at eye toward target."""
    f = normalize(sub(target, eye))
    r = normalize(cross(f, up))
    u = cross(r, f)
    # Rotation matrix columns: camera +X = r, +Y = u, +Z = -f.
    m = [[r[0], u[0], -f[0]], [r[1], u[1], -f[1]], [r[2], u[2], -f[2]]]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s]
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2.0
        q = [0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s]
    elif m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2.0
        q = [(m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s]
    else:
        s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2.0
        q = [(m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s]
    return q


def door(sun=False):
    """Veach's hard case (1997, fig. 11.3): the camera is in a room lit only
    through a door ajar. The lamp hangs in the next room; the view room gets
    a thin streak of direct light through the gap and everything else it
    shows is lit indirectly, after one or more bounces on either side.

    sun=True (door_sun): the next room has no ceiling and no lamp; a distant
    light (KHR_lights_punctual, the sun) shines into it from above, so the
    view room's light comes through the gap from a light end at infinity.
    Give a sky on the command line (--env-color) to add one."""
    gltf = Gltf('door_sun' if sun else 'door')
    white = gltf.add_material('white', [0.75, 0.75, 0.75, 1.0])
    floor = gltf.add_material('wood_floor', [0.55, 0.42, 0.30, 1.0])
    hole_x, hole_top = DOOR_HOLE_X, DOOR_HEIGHT

    closed_room(gltf, 'view_', (0.0, 5.0), dict(default=white, floor=floor), 'far')
    gltf.add_object('view_divider', wall_with_door(+WALL_HALF, +1, hole_x, hole_top), white)
    closed_room(gltf, 'lit_', (-4.0, 0.0), dict(default=white, floor=floor), 'near',
                open_faces=('ceiling',) if sun else ())
    gltf.add_object('lit_divider', wall_with_door(-WALL_HALF, -1, hole_x, hole_top), white)

    # Thin faces lining the opening between the two divider faces.
    jamb = Geometry()
    zs = (-WALL_HALF, WALL_HALF)
    jamb.rect(0, hole_x[0], +1, (0.0, hole_top), zs)
    jamb.rect(0, hole_x[1], -1, (0.0, hole_top), zs)
    jamb.rect(1, hole_top, -1, hole_x, zs)
    gltf.add_object('door_frame', jamb, white)

    # Door slab hinged at the hole's +x side, swung into the lit room so
    # the centre of its free edge sits DOOR_GAP behind the closed position.
    width = hole_x[1] - hole_x[0]
    angle = math.asin(DOOR_GAP / width)
    slab = Geometry()
    t = DOOR_THICKNESS * 0.5
    slab.box([hole_x[1] - width, 0.0, -t], [hole_x[1], DOOR_HEIGHT, t],
             angle=-angle, pivot=(hole_x[1], 0.0, 0.0))
    gltf.add_object('door_slab', slab, white)

    if sun:
        gltf.add_sun(DOOR_SUN_DIRECTION, DOOR_SUN_LUX)
    else:
        # The lamp: a downward-facing panel over the far half of the lit room.
        light = gltf.add_emitter('light', strength=DOOR_LIGHT)
        ceiling_light(gltf, DOOR_LIGHT_SIZE, 2.49, DOOR_LIGHT_XZ, light)
    eye, target = DOOR_EYE, DOOR_TARGET
    gltf.add_camera(eye, DOOR_YFOV, rotation=look_at_quaternion(eye, target))
    return gltf


def furnace(albedo=0.5, emission=1.0, scale=1.0, offset=0.0, light_outside=False):
    if not 0.0 <= albedo < 1.0:
        raise ValueError('furnace albedo must be in [0, 1)')
    if emission < 0.0:
        raise ValueError('furnace emission must be non-negative')
    gltf = Gltf('furnace')
    # emissiveFactor is limited to [0, 1]; larger values need the extension.
    # specularFactor 0 removes the Fresnel layer: a pure Lambertian of albedo rho,
    # so the analytic answer L_e / (1 - rho) holds exactly.
    emissive = [min(emission, 1.0)] * 3
    ext = {'KHR_materials_specular': {'specularFactor': 0.0}}
    if emission > 1.0:
        ext['KHR_materials_emissive_strength'] = {'emissiveStrength': emission}
    mat = gltf.add_material('furnace', [albedo, albedo, albedo, 1.0],
                            emissive=emissive, extensions=ext)
    # A cube of half-size `scale` centred at (offset, offset, offset): the stress
    # tests move it to 1e-4 and 1e5 units and 1e6 away from the origin.
    if not scale > 0.0:
        raise ValueError('furnace scale must be positive')
    lo, hi = offset - scale, offset + scale
    span = (lo, hi)
    g = Geometry()
    for axis in range(3):
        g.rect(axis, lo, +1, span, span)
        g.rect(axis, hi, -1, span, span)
    gltf.add_object('furnace_cube', g, mat)
    if light_outside:
        # A light above the closed cube: no path can reach the camera inside.
        light = gltf.add_emitter('outside_light', 10.0)
        gltf.add_object('outside_light', rect_geometry(1, hi + scale, -1, (lo, hi), (lo, hi)), light)
    gltf.add_camera([offset, offset, offset], 1.2)
    gltf.doc['scenes'][0]['extras'] = {'analytic_radiance': emission / (1.0 - albedo),
                                       'albedo': albedo, 'emission': emission}
    return gltf


POOL_WATER_Y = 0.5   # the water's mean level over the pool floor, metres
POOL_WAVE = 0.025    # wave amplitude


def pool():
    """A diffuse pool floor under a curved water surface (ior 1.33, smooth
    interpolated normals), lit by a small light and seen from above through
    the water: the floor's light comes as E S D S L paths (issue 23)."""
    gltf = Gltf('pool')
    white = gltf.add_material('white', WHITE_CORNELL)
    tile = gltf.add_material('tile', [0.55, 0.7, 0.75, 1.0])
    water = gltf.add_material('water', [1.0, 1.0, 1.0, 1.0], roughness=0.0, extensions={
        'KHR_materials_transmission': {'transmissionFactor': 1.0},
        'KHR_materials_ior': {'ior': 1.33},
        'KHR_materials_volume': {'thicknessFactor': POOL_WATER_Y}})
    light = gltf.add_emitter('light', strength=150.0)
    span = (-1.0, 1.0)
    gltf.add_object('pool_floor', rect_geometry(1, 0.0, +1, span, span), tile)
    for name, axis, value, facing in (('wall_back', 2, -1.0, +1), ('wall_front', 2, 1.0, -1),
                                      ('wall_left', 0, -1.0, +1), ('wall_right', 0, 1.0, -1)):
        u, v = ((0.0, 0.8), span) if axis == 0 else (span, (0.0, 0.8))
        gltf.add_object(name, rect_geometry(axis, value, facing, u, v), white)

    def height(x, z):
        return POOL_WATER_Y + POOL_WAVE * (math.sin(5.0 * x + 1.0) * math.cos(4.0 * z)
                                           + 0.6 * math.sin(7.0 * z - 3.0 * x))

    def gradient(x, z):
        return (POOL_WAVE * (5.0 * math.cos(5.0 * x + 1.0) * math.cos(4.0 * z) - 1.8 * math.cos(7.0 * z - 3.0 * x)),
                POOL_WAVE * (-4.0 * math.sin(5.0 * x + 1.0) * math.sin(4.0 * z) + 4.2 * math.cos(7.0 * z - 3.0 * x)))
    g = Geometry()
    g.heightfield(span, span, 48, height, gradient)
    gltf.add_object('water', g, water)
    ceiling_light(gltf, 0.3, 1.9, (0.35, -0.3), light)
    eye, target = [0.0, 2.3, 1.5], [0.0, 0.0, -0.1]
    gltf.add_camera(translation=eye, yfov=0.75, rotation=look_at_quaternion(eye, target))
    return gltf


def png_rgb(width, height, pixel):
    """PNG bytes of an 8-bit RGB image; pixel(x, y) -> (r, g, b)."""
    raw = b''.join(b'\x00' + bytes(c for x in range(width) for c in pixel(x, y)) for y in range(height))
    def chunk(kind, data):
        return (struct.pack('>I', len(data)) + kind + data
                + struct.pack('>I', zlib.crc32(kind + data) & 0xffffffff))
    return (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', width, height, 8, 2, 0, 0, 0))
            + chunk(b'IDAT', zlib.compress(raw, 9)) + chunk(b'IEND', b''))


def torus_geometry(major, minor, segments, rings):
    """Torus about +Y with smooth normals and uvs (u around, v across)."""
    g = Geometry()
    g.uvs = []
    for i in range(rings + 1):
        a = 2.0 * math.pi * i / rings
        for j in range(segments + 1):
            b = 2.0 * math.pi * j / segments
            n = [math.cos(a) * math.cos(b), math.sin(b), math.sin(a) * math.cos(b)]
            c = [major * math.cos(a), 0.0, major * math.sin(a)]
            g.positions.append([c[k] + minor * n[k] for k in range(3)])
            g.normals.append(n)
            g.uvs.append([4.0 * i / rings, j / segments])
    row = segments + 1
    for i in range(rings):
        for j in range(segments):
            v00 = i * row + j
            g.indices += [v00, v00 + 1, v00 + row, v00 + 1, v00 + row + 1, v00 + row]
    return g


def sphere_geometry(radius, segments, rings):
    g = Geometry()
    g.uv_sphere((0.0, 0.0, 0.0), radius, segments, rings)
    g.uvs = []
    for i in range(rings + 1):
        for j in range(segments + 1):
            g.uvs.append([4.0 * j / segments, 2.0 * i / rings])
    return g


def city():
    """A large scene for the benchmarks: 48 textured instances of three
    ~25k-triangle meshes (1.2M triangles once flattened) on a textured
    ground, lit by the default white sky (it has no lights)."""
    gltf = Gltf('city')
    checker = lambda a, b: png_rgb(64, 64, lambda x, y: a if ((x // 8) + (y // 8)) % 2 else b)
    tex = [gltf.add_texture_png(checker((200, 60, 40), (230, 220, 200))),
           gltf.add_texture_png(checker((40, 90, 200), (220, 230, 240))),
           gltf.add_texture_png(checker((60, 160, 70), (240, 240, 200))),
           gltf.add_texture_png(checker((90, 90, 90), (170, 170, 170)))]
    mats = []
    for k in range(4):
        mats.append(gltf.add_material('mat%d' % k, [1.0, 1.0, 1.0, 1.0], roughness=0.5 + 0.1 * k))
        gltf.doc['materials'][-1]['pbrMetallicRoughness']['baseColorTexture'] = {'index': tex[k]}
    meshes = [gltf.add_mesh('sphere', sphere_geometry(1.0, 160, 80), mats[0]),
              gltf.add_mesh('torus', torus_geometry(1.0, 0.35, 80, 160), mats[1]),
              gltf.add_mesh('ring', torus_geometry(0.9, 0.12, 64, 200), mats[2])]
    ground = Geometry()
    ground.quad([[-40.0, 0.0, 40.0], [40.0, 0.0, 40.0], [40.0, 0.0, -40.0], [-40.0, 0.0, -40.0]], (0.0, 1.0, 0.0))
    ground.uvs = [[0.0, 40.0], [40.0, 40.0], [40.0, 0.0], [0.0, 0.0]]
    gltf.add_node('ground', gltf.add_mesh('ground', ground, mats[3]))
    for i in range(48):
        x, z = (i % 8) * 4.0 - 14.0, (i // 8) * 4.0 - 10.0
        angle = 0.7 * i
        q = [0.0, math.sin(0.5 * angle), 0.0, math.cos(0.5 * angle)]
        s = 0.8 + 0.4 * ((i * 37) % 11) / 10.0
        gltf.add_node('instance%d' % i, meshes[i % 3], translation=[x, 1.2 * s, z], rotation=q, scale=[s, s, s])
    gltf.add_camera([0.0, 9.0, 22.0], 0.8, rotation=look_at_quaternion([0.0, 9.0, 22.0], [0.0, 0.0, -2.0]))
    return gltf


SCENES = {'cornell': cornell, 'caustic': caustic, 'door': door, 'door_sun': lambda: door(sun=True),
          'furnace': furnace, 'pool': pool, 'city': city}
DEFAULT_SCENES = ['caustic', 'cornell', 'door', 'door_sun', 'furnace', 'pool']  # city is large: written on request


def main():
    default_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'scenes')
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--scene', choices=sorted(SCENES), help='write only this scene')
    ap.add_argument('--dir', default=default_dir, help='output folder')
    ap.add_argument('--out', help='output file path (single scene, default furnace)')
    ap.add_argument('--furnace-albedo', type=float, default=0.5)
    ap.add_argument('--furnace-emission', type=float, default=1.0)
    ap.add_argument('--furnace-scale', type=float, default=1.0, help='half-size of the cube')
    ap.add_argument('--furnace-offset', type=float, default=0.0, help='centre of the cube on each axis')
    ap.add_argument('--furnace-light-outside', action='store_true',
                    help='a light outside the closed cube, which the camera inside can never see')
    args = ap.parse_args()

    names = [args.scene] if args.scene else DEFAULT_SCENES
    if args.out and not args.scene:
        names = ['furnace']
    for name in names:
        try:
            if name == 'furnace':
                gltf = furnace(args.furnace_albedo, args.furnace_emission, args.furnace_scale,
                               args.furnace_offset, args.furnace_light_outside)
            else:
                gltf = SCENES[name]()
        except ValueError as err:
            ap.error(str(err))
        path = args.out or os.path.join(args.dir, name + '.gltf')
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, 'w') as f:
            f.write(gltf.to_json())
        print('wrote %s' % os.path.normpath(path))


if __name__ == '__main__':
    main()
