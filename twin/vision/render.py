"""Synthetic tracking-station frames with pyrender (offscreen, EGL/llvmpipe on the CPU) and
their exact ground truth.

One :class:`StationRenderer` keeps its OpenGL context, scene, table, lights and the meshes
of every piece it has drawn, so a batch of frames only moves nodes.  Per frame it returns
the RGB image (h, w, 3) uint8 and a :class:`twin.records.vision.FrameTruth` with the true
camera, every piece's pose and station outline, and the marker corners projected through
the true camera (distortion included).  The optical chain after rasterising: lens
distortion (remap) → blur → exposure gain → sensor noise → 8-bit quantisation.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Iterable, Sequence

import numpy as np

from twin.errors import ConfigError
from twin.records.vision import CameraModel, FrameTruth, PieceTruth
from twin.vision.camera import distortion_maps, matrix_pose, project_points, pyrender_camera, station_T_camera, with_pose
from twin.vision.markers import label_image, label_size, marker_object_points
from twin.vision.station import LABEL_THICKNESS, NOMINAL_THICKNESS, Placement, StationConfig, load_station

__all__ = ["VARY_KNOBS", "Variation", "draw_variation", "parse_vary", "StationRenderer", "view_polygon"]

#: Names accepted by ``--vary``.
VARY_KNOBS = ("lighting", "noise", "blur", "exposure", "pose", "marker-size", "occlusion")


@dataclass(frozen=True)
class Variation:
    """Knobs of one frame (defaults: nominal).

    Attributes:
        light_scale: multiplies every light's intensity.
        light_tilt_deg, light_azimuth_deg: the key light's direction away from the configured one.
        noise_sigma: Gaussian sensor noise (DN of 255).
        blur_sigma: Gaussian blur (px).
        exposure: gain on the image.
        jitter_m, jitter_deg: camera pose error (position m, rotation deg), applied at random.
        marker_scale: printed marker size / nominal.
        occlusion: cover part of one marker with an occluder.
    """

    light_scale: float = 1.0
    light_tilt_deg: float = 0.0
    light_azimuth_deg: float = 0.0
    noise_sigma: float = 0.0
    blur_sigma: float = 0.0
    exposure: float = 1.0
    jitter_m: float = 0.0
    jitter_deg: float = 0.0
    marker_scale: float = 1.0
    occlusion: bool = False


def parse_vary(text: str | None) -> tuple[str, ...]:
    """``"lighting,noise"`` → ``("lighting", "noise")``; unknown names raise :class:`ConfigError`."""
    if not text:
        return ()
    knobs = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in knobs if k not in VARY_KNOBS]
    if bad:
        raise ConfigError(f"--vary {', '.join(bad)}: unknown; valid knobs are {', '.join(VARY_KNOBS)}")
    return knobs


def draw_variation(knobs: Iterable[str], rng: np.random.Generator) -> Variation:
    """A random :class:`Variation` for the named knobs (the others stay nominal)."""
    knobs = set(knobs)
    v = Variation()
    if "lighting" in knobs:
        v = replace(v, light_scale=float(rng.uniform(0.5, 1.6)), light_tilt_deg=float(rng.uniform(0, 40)),
                    light_azimuth_deg=float(rng.uniform(-180, 180)))
    if "noise" in knobs:
        v = replace(v, noise_sigma=float(rng.uniform(1.0, 4.0)))
    if "blur" in knobs:
        v = replace(v, blur_sigma=float(rng.uniform(0.3, 1.2)))
    if "exposure" in knobs:
        v = replace(v, exposure=float(rng.uniform(0.7, 1.3)))
    if "pose" in knobs:
        v = replace(v, jitter_m=0.005, jitter_deg=0.5)
    if "marker-size" in knobs:
        v = replace(v, marker_scale=float(rng.uniform(0.8, 1.2)))
    if "occlusion" in knobs:
        v = replace(v, occlusion=True)
    return v


def view_polygon(camera: CameraModel, z: float = 0.0, inset_px: float = 4.0) -> np.ndarray:
    """The part of the plane ``z`` the camera sees: polygon (4, 2) m, station frame."""
    from twin.vision.camera import pixels_to_plane

    w, h, d = camera.width - 1, camera.height - 1, inset_px
    uv = np.array([[d, d], [w - d, d], [w - d, h - d], [d, h - d]], float)
    return pixels_to_plane(camera, uv, z)[:, :2]


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _look_along(direction: Sequence[float]) -> np.ndarray:
    """A node pose (4, 4) whose -z axis points along ``direction`` (a pyrender light)."""
    d = np.asarray(direction, float)
    z = -d / np.linalg.norm(d)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return T


class StationRenderer:
    """Renders the station for one camera model; reuse it for a batch of frames.

    Args:
        camera: the camera model (size, intrinsics, distortion, nominal pose).
        station: table, lights and surfaces (default: ``scenes/tracking_station/station.toml``).
    """

    def __init__(self, camera: CameraModel, station: StationConfig | None = None):
        import pyrender

        self.camera = camera
        self.station = station or load_station()
        self._pr = pyrender
        self.renderer = pyrender.OffscreenRenderer(camera.width, camera.height)
        _keep_display_while_in_use(self.renderer)
        _read_colour_only(self.renderer)
        self._shaders = _use_lean_shader(self.renderer)
        s = self.station
        # the floor around the table is the clear colour (a grey workshop floor): no overdraw
        self.scene = pyrender.Scene(bg_color=(0.45, 0.45, 0.45, 1.0), ambient_light=(s.ambient,) * 3)
        L, W = s.table_size
        self.scene.add(self._quad_mesh(L, W, s.table), pose=_translate(L / 2, W / 2, 0.0))
        self.key = self.scene.add(pyrender.DirectionalLight(intensity=s.key_light_intensity),
                                  pose=_look_along(s.key_light_direction))
        self.fill = self.scene.add(pyrender.DirectionalLight(intensity=s.fill_light_intensity),
                                   pose=_look_along((-0.4, -0.3, -1.0)))
        pc, pose = pyrender_camera(camera)
        self.cam_node = self.scene.add(pc, pose=pose)
        self._meshes: dict[tuple, object] = {}
        self._nodes: list = []
        self._occluder = None

    # -- meshes -------------------------------------------------------------------------
    def _material(self, surf, texture=None):
        pr = self._pr
        kw = dict(baseColorFactor=(*surf.base_colour, 1.0), metallicFactor=surf.metallic,
                  roughnessFactor=surf.roughness)
        if texture is not None:
            kw["baseColorTexture"] = texture
            kw["baseColorFactor"] = (1.0, 1.0, 1.0, 1.0)
        return pr.MetallicRoughnessMaterial(**kw)

    def _quad_mesh(self, L: float, W: float, surf, z: float = 0.0, texture=None):
        pr = self._pr
        pos = np.array([[-L / 2, -W / 2, z], [L / 2, -W / 2, z], [L / 2, W / 2, z], [-L / 2, W / 2, z]], np.float32)
        prim = pr.Primitive(positions=pos, normals=np.tile([0.0, 0.0, 1.0], (4, 1)).astype(np.float32),
                            texcoord_0=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32),
                            indices=np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
                            material=self._material(surf, texture))
        return pr.Mesh([prim])

    def _piece_mesh(self, piece, marker_scale: float):
        key = (piece.id, piece.outline, piece.thickness, piece.colour, piece.metal,
               piece.marker_id, piece.marker_pose, marker_scale)
        mesh = self._meshes.get(key)
        if mesh is not None:
            return mesh
        pr = self._pr
        from twin.vision.station import piece_marker_pose

        t = piece.thickness or NOMINAL_THICKNESS
        prims = [self._body_primitive(np.asarray(piece.outline, float), t,
                                      self._material(self.station.surface(piece.colour, piece.metal)))]
        mp = piece_marker_pose(piece)
        if mp is not None:
            spec = self.camera.markers
            side = label_size(spec.dictionary, spec.size_m * marker_scale)
            img = label_image(spec.dictionary, int(piece.marker_id))
            tex = pr.Texture(source=np.ascontiguousarray(np.repeat(img[:, :, None], 3, axis=2)), source_channels="RGB",
                             sampler=pr.Sampler(magFilter=0x2600, minFilter=0x2703))  # NEAREST, LINEAR_MIPMAP_LINEAR
            paper = replace(self.station.surface("white", "paper"), metallic=0.0, roughness=0.9)
            quad = self._quad_mesh(side, side, paper, z=0.0, texture=tex).primitives[0]
            T = np.eye(4)
            T[:3, :3] = _rot_z(mp[2])
            T[:3, 3] = (mp[0], mp[1], t + LABEL_THICKNESS)
            quad.positions = (np.c_[quad.positions, np.ones(4)] @ T.T)[:, :3].astype(np.float32)
            prims.append(quad)
        mesh = pr.Mesh(prims)
        if len(self._meshes) > 2000:
            self._meshes.clear()
        self._meshes[key] = mesh
        return mesh

    def _body_primitive(self, outline: np.ndarray, t: float, material):
        """Top face (constrained Delaunay of the outline) and side walls, piece frame."""
        import shapely

        poly = shapely.Polygon(outline)
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
        top = np.array([np.asarray(tr.exterior.coords)[:3] for tr in tris])  # (m, 3, 2)
        # orient every triangle counter-clockwise (normal +z)
        cross = ((top[:, 1, 0] - top[:, 0, 0]) * (top[:, 2, 1] - top[:, 0, 1])
                 - (top[:, 1, 1] - top[:, 0, 1]) * (top[:, 2, 0] - top[:, 0, 0]))
        top[cross < 0] = top[cross < 0][:, ::-1]
        top_pos = np.concatenate([top.reshape(-1, 2), np.full((top.size // 2, 1), t)], axis=1)
        top_nrm = np.tile([0.0, 0.0, 1.0], (len(top_pos), 1))
        ring = outline if poly.exterior.is_ccw else outline[::-1]
        p, q = ring, np.roll(ring, -1, axis=0)
        e = q - p
        n = np.column_stack([e[:, 1], -e[:, 0], np.zeros(len(e))])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        z0, z1 = np.zeros((len(p), 1)), np.full((len(p), 1), t)
        quads = np.stack([np.c_[p, z0], np.c_[q, z0], np.c_[q, z1], np.c_[p, z0], np.c_[q, z1], np.c_[p, z1]], axis=1)
        side_pos = quads.reshape(-1, 3)
        side_nrm = np.repeat(n, 6, axis=0)
        return self._pr.Primitive(positions=np.vstack([top_pos, side_pos]).astype(np.float32),
                                  normals=np.vstack([top_nrm, side_nrm]).astype(np.float32), material=material)

    # -- frames -------------------------------------------------------------------------
    def render(self, placements: Sequence[Placement], variation: Variation = Variation(), seed: int = 0,
               image_name: str = "") -> tuple[np.ndarray, FrameTruth]:
        """Render one frame.

        Returns:
            ``(rgb, truth)``: the image (h, w, 3) uint8 and its ground truth.
        """
        rng = np.random.default_rng(seed)
        v = variation
        cam = self.camera
        if v.jitter_m or v.jitter_deg:
            axis = rng.normal(size=3)
            ang = math.radians(v.jitter_deg) * rng.uniform(-1, 1)
            import cv2

            R, _ = cv2.Rodrigues(axis / np.linalg.norm(axis) * ang)
            T = station_T_camera(cam)
            T[:3, :3] = R @ T[:3, :3]
            T[:3, 3] += rng.uniform(-1, 1, 3) * v.jitter_m
            cam = with_pose(cam, T)
        _, cam_pose = pyrender_camera(cam)
        self.scene.set_pose(self.cam_node, cam_pose)
        self._apply_lights(v)

        for node in self._nodes:
            self.scene.remove_node(node)
        self._nodes = []
        truths = []
        size = cam.markers.size_m * v.marker_scale
        occ_target = int(rng.integers(len(placements))) if (v.occlusion and placements) else None
        for i, pl in enumerate(placements):
            mesh = self._piece_mesh(pl.piece, v.marker_scale)
            self._nodes.append(self.scene.add(mesh, pose=pl.matrix()))
            truths.append(self._truth(pl, cam, size, occluded=(i == occ_target)))
        if occ_target is not None:
            self._add_occluder(placements[occ_target], size, rng)
        rgb = self.renderer.render(self.scene)[0]
        rgb = _post(rgb, cam, v, rng)
        truth = FrameTruth(image=image_name, camera=cam, pieces=tuple(truths), variation=asdict(v), seed=seed)
        return rgb, truth

    def _apply_lights(self, v: Variation) -> None:
        s = self.station
        self.key.light.intensity = s.key_light_intensity * v.light_scale
        self.fill.light.intensity = s.fill_light_intensity * v.light_scale
        kd = np.asarray(s.key_light_direction, float)
        if v.light_tilt_deg:
            tilt, az = math.radians(v.light_tilt_deg), math.radians(v.light_azimuth_deg)
            kd = np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), -math.cos(tilt)])
        self.scene.set_pose(self.key, _look_along(kd))
        self.scene.ambient_light = np.full(3, s.ambient * v.light_scale)

    def render_board(self, board_image: np.ndarray, size_m: tuple[float, float], T_station_board: np.ndarray,
                     variation: Variation = Variation(), seed: int = 0) -> np.ndarray:
        """Render a printed board (a ChArUco target) alone over the table.

        Args:
            board_image: the print, grey (h, w) uint8; its top-left pixel is the board
                frame's origin, x along its columns, y along its rows (OpenCV's board
                frame, z into the print).
            size_m: the print's (width, height) in m.
            T_station_board: board frame in the station frame (4, 4).

        Returns:
            The image (h, w, 3) uint8, through the same optical chain as :meth:`render`.
        """
        pr = self._pr
        rng = np.random.default_rng(seed)
        W, H = size_m
        key = ("board", board_image.shape, hash(board_image.tobytes()), W, H)
        mesh = self._meshes.get(key)
        if mesh is None:
            tex = pr.Texture(source=np.ascontiguousarray(np.repeat(board_image[:, :, None], 3, axis=2)),
                             source_channels="RGB", sampler=pr.Sampler(magFilter=0x2600, minFilter=0x2703))
            paper = replace(self.station.surface("white", "paper"), metallic=0.0, roughness=0.9)
            pos = np.array([[0, 0, 0], [W, 0, 0], [W, H, 0], [0, H, 0]], np.float32)
            prim = pr.Primitive(positions=pos, normals=np.tile([0.0, 0.0, -1.0], (4, 1)).astype(np.float32),
                                texcoord_0=np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32),
                                indices=np.array([[0, 2, 1], [0, 3, 2]], np.uint32),
                                material=self._material(paper, tex))
            mesh = self._meshes[key] = pr.Mesh([prim])
        for node in self._nodes:
            self.scene.remove_node(node)
        self._nodes = [self.scene.add(mesh, pose=np.asarray(T_station_board, float))]
        _, cam_pose = pyrender_camera(self.camera)
        self.scene.set_pose(self.cam_node, cam_pose)
        self._apply_lights(variation)
        rgb = self.renderer.render(self.scene)[0]
        return _post(rgb, self.camera, variation, rng)

    def _add_occluder(self, pl: Placement, size: float, rng: np.random.Generator) -> None:
        """A dark block (a hand, a tool) 5 cm above the sheet, over one side of the marker."""
        m = pl.marker_station()
        if m is None:
            return
        ang = rng.uniform(-math.pi, math.pi)
        c = np.array([m[0], m[1]]) + 0.55 * size * np.array([math.cos(ang), math.sin(ang)])
        from twin.vision.station import Surface

        box = self._quad_mesh(0.6 * size, 0.6 * size, Surface((0.05, 0.04, 0.04), 0.0, 0.9))
        self._nodes.append(self.scene.add(box, pose=_translate(c[0], c[1], m[2] + 0.05)))

    def _truth(self, pl: Placement, cam: CameraModel, size: float, occluded: bool) -> PieceTruth:
        piece = pl.piece
        m = pl.marker_station()
        corners = None
        if m is not None:
            P = marker_object_points(size) @ _rot_z(m[3]).T + np.array(m[:3])
            corners = tuple(tuple(float(c) for c in uv) for uv in project_points(cam, P))
        T = pl.matrix()
        return PieceTruth(
            id=piece.id, marker_id=piece.marker_id, pose_station_piece=matrix_pose(T), yaw_rad=pl.yaw,
            thickness=piece.thickness or NOMINAL_THICKNESS, colour=piece.colour, metal=piece.metal,
            outline_station=tuple(tuple(float(c) for c in xy) for xy in pl.outline_station()),
            marker_pose_station=m, marker_size_m=size if m is not None else None,
            marker_corners_px=corners, occluded=occluded)

    def close(self) -> None:
        """Release the OpenGL context."""
        if self.renderer is not None:
            self.renderer.delete()
            self.renderer = None
        if self._shaders is not None:
            self._shaders.cleanup()
            self._shaders = None

    def __enter__(self) -> "StationRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _translate(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _post(rgb: np.ndarray, cam: CameraModel, v: Variation, rng: np.random.Generator) -> np.ndarray:
    """Lens distortion, blur, exposure and noise on a rendered image (h, w, 3) uint8."""
    import cv2

    maps = distortion_maps(cam)
    if maps is not None:
        rgb = cv2.remap(rgb, maps[0], maps[1], interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    if v.blur_sigma > 0:
        rgb = cv2.GaussianBlur(rgb, (0, 0), v.blur_sigma)
    if v.exposure != 1.0 or v.noise_sigma > 0:
        f = rgb.astype(np.float32) * v.exposure
        if v.noise_sigma > 0:
            f += rng.normal(0.0, v.noise_sigma, f.shape).astype(np.float32)
        rgb = np.clip(f + 0.5, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(rgb)


_LIVE_EGL: dict[int, int] = {}


def _keep_display_while_in_use(offscreen) -> None:
    """Let several renderers live side by side: pyrender's EGL platform terminates the EGL
    display when one renderer is deleted, which breaks every other context on it.  Here the
    display is terminated only when its last renderer goes."""
    plat = offscreen._platform
    disp = getattr(plat, "_egl_display", None)
    if disp is None:  # not EGL (e.g. OSMesa): nothing to do
        return
    import ctypes

    key = int(ctypes.cast(disp, ctypes.c_void_p).value or 0)  # the display handle, shared
    _LIVE_EGL[key] = _LIVE_EGL.get(key, 0) + 1

    def delete_context():
        from OpenGL.EGL import eglDestroyContext, eglTerminate

        if plat._egl_display is None:
            return
        if plat._egl_context is not None:
            eglDestroyContext(plat._egl_display, plat._egl_context)
            plat._egl_context = None
        _LIVE_EGL[key] -= 1
        if _LIVE_EGL[key] == 0:
            eglTerminate(plat._egl_display)
        plat._egl_display = None

    plat.delete_context = delete_context


def _read_colour_only(offscreen) -> None:
    """Make a ``pyrender.OffscreenRenderer`` read back colour only (no depth).

    pyrender 0.1.45 (pinned in pyproject) always reads and linearises the depth buffer,
    a third of a frame's time on llvmpipe; the station renderer never uses depth.  This
    replaces the private ``Renderer._read_main_framebuffer`` of that version.
    """
    rr = offscreen._renderer

    def read(scene, flags):
        from OpenGL import GL

        w, h = rr._main_fb_dims
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, rr._main_fb_ms)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, rr._main_fb)
        GL.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL.GL_COLOR_BUFFER_BIT, GL.GL_LINEAR)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, rr._main_fb)
        buf = GL.glReadPixels(0, 0, w, h, GL.GL_RGB, GL.GL_UNSIGNED_BYTE)
        return np.flip(np.frombuffer(buf, np.uint8).reshape(h, w, 3), axis=0), None

    rr._read_main_framebuffer = read


#: Fragment shader replacing pyrender's ``mesh.frag``: the same metallic-roughness BRDF
#: (Schlick Fresnel, Smith-Schlick G, GGX D), directional lights and ambient only, nothing
#: the station does not use.  Images match pyrender's to 1 DN; 2.6x less CPU per frame on
#: llvmpipe (measured: 290 vs 110 CPU-ms at 1280x960).
LEAN_MESH_FRAG = """#version 330 core
// Lean variant of pyrender 0.1.45's mesh.frag (MIT licence, Matthew Matl): metallic-roughness
// materials, an optional base colour texture, directional lights and ambient only -- the
// same BRDF terms (Schlick Fresnel, Smith-Schlick G, GGX D), so images match pyrender's.
struct DirectionalLight { vec3 color; float intensity; vec3 direction; };
struct Material {
    vec3 emissive_factor;
    vec4 base_color_factor;
    float metallic_factor;
    float roughness_factor;
#ifdef HAS_BASE_COLOR_TEX
    sampler2D base_color_texture;
#endif
};
uniform Material material;
uniform DirectionalLight directional_lights[MAX_DIRECTIONAL_LIGHTS];
uniform int n_directional_lights;
uniform vec3 cam_pos;
uniform vec3 ambient_light;
in vec3 frag_position;
#ifdef NORMAL_LOC
in vec3 frag_normal;
#endif
#ifdef TEXCOORD_0_LOC
in vec2 uv_0;
#endif
out vec4 frag_color;
const float PI = 3.141592653589793;
const float min_roughness = 0.04;

void main()
{
    float roughness = clamp(material.roughness_factor, min_roughness, 1.0);
    float metallic = clamp(material.metallic_factor, 0.0, 1.0);
    vec4 base_color = material.base_color_factor;
#ifdef HAS_BASE_COLOR_TEX
    vec4 s = texture(material.base_color_texture, uv_0);
    vec3 lin = mix(s.rgb / 12.92, pow((s.rgb + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), s.rgb));
    base_color = base_color * vec4(lin, s.a);
#endif
    vec3 c_diff = base_color.rgb * (1.0 - min_roughness) * (1.0 - metallic);
    vec3 f0 = mix(vec3(min_roughness), base_color.rgb, metallic);
#ifdef NORMAL_LOC
    vec3 n = normalize(frag_normal);
#else
    vec3 n = normalize(cam_pos - frag_position);
#endif
    vec3 v = normalize(cam_pos - frag_position);
    float nv = clamp(abs(dot(n, v)), 0.001, 1.0);
    float r = roughness + 1.0;
    float k = r * r / 8.0;
    float g1 = nv / (nv * (1.0 - k) + k);
    float a = roughness * roughness;
    float a2 = a * a;
    vec3 color = base_color.rgb * ambient_light;
    for (int i = 0; i < n_directional_lights; i++) {
        vec3 l = -directional_lights[i].direction;
        vec3 h = normalize(l + v);
        float nl = clamp(dot(n, l), 0.001, 1.0);
        float nh = clamp(dot(n, h), 0.0, 1.0);
        float vh = clamp(dot(v, h), 0.0, 1.0);
        float x = 1.0 - vh;
        float x2 = x * x;
        vec3 F = f0 + (1.0 - f0) * (x2 * x2 * x);
        float G = g1 * nl / (nl * (1.0 - k) + k);
        float d = nh * nh * (a2 - 1.0) + 1.0;
        float D = a2 / (PI * d * d);
        vec3 radiance = directional_lights[i].intensity * directional_lights[i].color;
        color += nl * radiance * ((1.0 - F) * c_diff / PI + F * (G * D / (4.0 * nl * nv + 0.001)));
    }
    frag_color = clamp(vec4(pow(color, vec3(1.0 / 2.2)), base_color.a), 0.0, 1.0);
}
"""


def _use_lean_shader(offscreen):
    """Point a ``pyrender.OffscreenRenderer`` at :data:`LEAN_MESH_FRAG` (with pyrender's own
    ``mesh.vert``), written to a temporary shader directory that lives as long as the renderer."""
    import shutil
    import tempfile
    from pathlib import Path

    import pyrender
    from pyrender.shader_program import ShaderProgramCache

    tmp = tempfile.TemporaryDirectory(prefix="twin-shaders-")
    src = Path(pyrender.__file__).parent / "shaders"
    for f in src.iterdir():  # every other program (depth, flat, ...) stays pyrender's
        if f.is_file():
            shutil.copy(f, Path(tmp.name) / f.name)
    (Path(tmp.name) / "mesh.frag").write_text(LEAN_MESH_FRAG)
    rr = offscreen._renderer
    rr._program_cache.clear()
    rr._program_cache = ShaderProgramCache(shader_dir=tmp.name)
    return tmp
