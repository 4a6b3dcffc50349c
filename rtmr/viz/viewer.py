"""Figure-2-style pictures of the gridworlds, drawn outside jit with numpy and PIL.

A frame shows, on the left, the whole world (gray walls, red obstacles, blue goal, green agent,
green plan line) with the agent's view outlined; on the right, the agent's own observation, one
tile per channel plus a colour composite; on top, the step number t, the wait counter w and the
delay δ of the latest request.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import numpy as np

from rtmr.envs.gridworld.observation import CHANNELS, GOAL, OBSTACLES, PLAN, WALLS

WHITE = (255, 255, 255)
GRAY = (128, 128, 128)
RED = (220, 40, 40)
BLUE = (40, 90, 230)
GREEN = (30, 170, 60)
PLAN_GREEN = (20, 120, 40)
VIEW = (255, 160, 0)
BLACK = (0, 0, 0)

#: a policy for the renderer: (key, one RealTimeState, one RealTimeObservation) -> [] int32 action


def _font(size: int):
    """DejaVu Sans (shipped with matplotlib, it has δ), else PIL's default font."""
    from PIL import ImageFont

    try:
        from matplotlib import font_manager

        return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    except (ImportError, OSError):
        try:
            return ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1
            return ImageFont.load_default()


def draw_world(env: Any, state: Any, scale: int = 3):
    """The whole world of one real-time state as a PIL image (``scale`` pixels per unit).

    Args:
        env: a ``RealTimeEnv`` around a gridworld (``env.env`` is the gridworld).
        state: one (unbatched) ``RealTimeState``, device or host arrays.
        scale: pixels per world unit.
    """
    from PIL import Image, ImageDraw

    world = env.env
    s = jax.device_get(state)
    es = s.env_state
    image = Image.new("RGB", (world.width * scale, world.height * scale), WHITE)
    draw = ImageDraw.Draw(image)
    cell = world.width // world.walls.shape[1]
    for j, i in zip(*np.nonzero(world.walls)):
        draw.rectangle([i * cell * scale, j * cell * scale, (i + 1) * cell * scale - 1, (j + 1) * cell * scale - 1], fill=GRAY)

    def box(center, half, color, outline=None):
        x, y = float(center[0]), float(center[1])
        draw.rectangle([(x - half) * scale, (y - half) * scale, (x + half) * scale - 1, (y + half) * scale - 1],
                       fill=color, outline=outline)

    for p in np.asarray(es.obstacles.position):
        if world.obstacle_kind == "disk":
            r = world.obstacle_size
            draw.ellipse([(p[0] - r) * scale, (p[1] - r) * scale, (p[0] + r) * scale, (p[1] + r) * scale], fill=RED)
        else:
            box(p, world.obstacle_size, RED)
    box(es.goal.position, 2, BLUE)
    count = int(s.plan.count)
    if count > 0:
        points = [(float(x) * scale, float(y) * scale) for x, y in np.asarray(s.plan.waypoints)[:count]]
        if count == 1:
            points = points * 2
        draw.line(points, fill=PLAN_GREEN, width=max(1, scale))
    box(es.agent, 2, GREEN, outline=BLACK)
    origin = np.asarray(es.agent) - world.view_size // 2 * cell
    side = world.view_size * cell
    draw.rectangle([origin[0] * scale, origin[1] * scale, (origin[0] + side) * scale - 1, (origin[1] + side) * scale - 1],
                   outline=VIEW, width=2)
    return image


def draw_glide(env: Any, state: Any, scale: int = 3):
    """The whole Glide world of one real-time state as a PIL image (``scale`` pixels per unit):
    the wall band, the drifting disks, the goal, the plan, the agent with its velocity, and the
    agent's view."""
    from PIL import Image, ImageDraw

    from rtmr.envs.glide.observation import PIXEL

    world, arena = env.env, env.env.arena
    s = jax.device_get(state)
    es = s.env_state
    side = int(round(arena.size * scale))
    image = Image.new("RGB", (side, side), GRAY)
    draw = ImageDraw.Draw(image)
    inner = arena.wall * scale
    draw.rectangle([inner, inner, side - inner - 1, side - inner - 1], fill=WHITE)

    def disk(center, r, color, outline=None):
        x, y = float(center[0]), float(center[1])
        draw.ellipse([(x - r) * scale, (y - r) * scale, (x + r) * scale, (y + r) * scale], fill=color, outline=outline)

    for p in np.asarray(es.obstacles.position):
        disk(p, arena.obstacle_radius, RED)
    disk(es.goal.position, arena.goal_radius, BLUE)
    count = int(s.plan.count)
    if count > 0:
        points = [(float(x) * scale, float(y) * scale) for x, y in np.asarray(s.plan.waypoints)[:count]]
        draw.line(points * 2 if count == 1 else points, fill=PLAN_GREEN, width=max(1, scale))
    a, v = np.asarray(es.agent, float), np.asarray(es.velocity, float)
    draw.line([tuple(a * scale), tuple((a + 4 * v) * scale)], fill=BLACK, width=max(1, scale // 2))  # 4 steps on
    disk(es.agent, arena.agent_radius, GREEN, outline=BLACK)
    half = world.view_size * PIXEL / 2
    draw.rectangle([(a[0] - half) * scale, (a[1] - half) * scale, (a[0] + half) * scale - 1, (a[1] + half) * scale - 1],
                   outline=VIEW, width=2)
    return image


def observation_tiles(obs: np.ndarray, tile: int = 128) -> list[tuple[str, Any]]:
    """The observation's channels as grayscale tiles plus a colour composite, with their names.

    Args:
        obs: [N, N, 5] uint8 observation image.
        tile: tile side in pixels.
    """
    from PIL import Image

    obs = np.asarray(obs)
    tiles = []
    for c, name in enumerate(CHANNELS):
        tiles.append((name, Image.fromarray(obs[:, :, c]).resize((tile, tile), Image.NEAREST)))
    f = obs.astype(np.float32) / 255.0
    rgb = np.ones(obs.shape[:2] + (3,), np.float32)
    for c, color in ((WALLS, GRAY), (PLAN, PLAN_GREEN), (GOAL, BLUE), (OBSTACLES, RED)):
        a = f[:, :, c : c + 1]
        rgb = rgb * (1 - a) + a * (np.array(color, np.float32) / 255.0)
    n = obs.shape[0]
    rgb[n // 2 - 1 : n // 2 + 1, n // 2 - 1 : n // 2 + 1] = np.array(GREEN) / 255.0  # the agent
    composite = Image.fromarray((rgb * 255).astype(np.uint8)).resize((tile, tile), Image.NEAREST)
    tiles.append(("composite (agent green)", composite))
    return tiles


def spec_tiles(base: Any, spec: Any, tile: int = 128) -> tuple[list[tuple[str, Any]], str]:
    """Any environment's observation as its image channels in grayscale (named by its
    ``ObservationSpec``), and its vector as text."""
    from PIL import Image

    from rtmr.core.interface import observation_parts

    image, vector = observation_parts(base, ())  # as the network reads it: image [1, H, W, C] in [0, 1]
    tiles = []
    if image is not None:
        scaled = np.round(np.clip(np.asarray(image[0]), 0.0, 1.0) * 255).astype(np.uint8)
        for c in range(scaled.shape[-1]):
            name = spec.channels[c] if spec.channels else f"channel {c}"
            tiles.append((name, Image.fromarray(scaled[:, :, c]).resize((tile, tile), Image.NEAREST)))
    text = "" if vector is None else "vector " + np.array2string(np.asarray(vector).ravel()[:8], precision=2)
    return tiles, text


def render_frame(env: Any, state: Any, params: Any, observation: Any | None = None, scale: int = 3, title: str = ""):
    """One frame: the world, the agent's observation channels, and t, w, δ. For an environment
    other than the gridworlds and Glide, the observation alone (its image channels, its vector as
    text).

    Args:
        env: a ``RealTimeEnv``.
        state: one ``RealTimeState``.
        params: the ``RealTimeParams``.
        observation: the ``RealTimeObservation`` of ``state`` (computed when None).
        scale: world pixels per unit.
        title: text put before the counters.

    Returns:
        PIL.Image (RGB).
    """
    from PIL import Image, ImageDraw

    if observation is None:
        observation = env.observe(state, params)
    from rtmr.envs.gridworld.env import GridWorld

    s = jax.device_get(state)
    tile = 128
    extra = ""
    from rtmr.envs.glide import Glide

    if isinstance(env.env, GridWorld):
        world_image = draw_world(env, s, scale)
        tiles = observation_tiles(np.asarray(jax.device_get(observation.base)), tile)
        named = len(CHANNELS)
    else:
        world_image = draw_glide(env, s, scale) if isinstance(env.env, Glide) else Image.new("RGB", (0, 0), WHITE)
        tiles, extra = spec_tiles(jax.device_get(observation.base), env.env.observation_spec(), tile)
        named = len(tiles)
    header, label, gap = 28, 16, 8
    cols = 2
    rows = (len(tiles) + cols - 1) // cols
    font = _font(14)
    small = _font(11)
    text = (
        f"{title}  t={int(s.t)}  w={int(s.wait)}  δ={int(s.delay)}  w/δ={float(observation.wait_fraction):.2f}"
        f"  plan={int(s.plan.count)} pts  requested={int(s.plans_requested)}  {extra}"
    ).rstrip()
    text_width = int(ImageDraw.Draw(Image.new("RGB", (1, 1))).textlength(text, font=font)) + 8
    width = max(world_image.width + gap + cols * (tile + gap), text_width)
    height = header + max(world_image.height, rows * (tile + label + gap))
    frame = Image.new("RGB", (width, height), WHITE)
    frame.paste(world_image, (0, header))
    draw = ImageDraw.Draw(frame)
    draw.text((4, 6), text, fill=BLACK, font=font)
    x0 = world_image.width + gap
    for k, (name, im) in enumerate(tiles):
        r, c = divmod(k, cols)
        x = x0 + c * (tile + gap)
        y = header + r * (tile + label + gap)
        draw.text((x, y), f"{k}: {name}" if k < named else name, fill=BLACK, font=small)
        frame.paste(im, (x, y + label))
        draw.rectangle([x - 1, y + label - 1, x + tile, y + label + tile], outline=GRAY)
    return frame


def save_gif(frames: Sequence[Any], path: str, fps: float = 10.0) -> None:
    """Write frames (PIL images or [H, W, 3] uint8 arrays) as an animated GIF that loops."""
    import imageio.v2 as imageio

    imageio.mimsave(path, [np.asarray(f) for f in frames], duration=1.0 / fps, loop=0)


def save_png(frame: Any, path: str) -> None:
    """Write one frame as a PNG."""
    from PIL import Image

    (frame if isinstance(frame, Image.Image) else Image.fromarray(np.asarray(frame))).save(path)
