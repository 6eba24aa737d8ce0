"""The robot-vision cost of the guidance benchmark (``bench/guidance.py --vision-envs``): the camera's render
per backend, the frame history push against the shift it replaced, and the frozen encoder per call as it
ran before, eager, eager + CUDA graph, compiled and compiled + CUDA graph, with TFLOP/s and GB/s of a
modelled traffic (``encoder_traffic_bytes``)."""

from __future__ import annotations

import dataclasses
import time

import torch

from dexmani_warp.benchmarks.guidance_iteration import Progress, set_encoder


def encoder_flops(cfg) -> float:
    """FLOPs of one env's unmasked encoder pass (torch's FLOP counter on CPU: matmuls and attention)."""
    from torch.utils.flop_counter import FlopCounterMode

    from dexmani_warp.prior.encoder import VisualTactileEncoder

    enc = VisualTactileEncoder(cfg).eval()
    rgb = torch.zeros(1, cfg.history, 3, cfg.image_size, cfg.image_size, dtype=torch.uint8)
    with torch.no_grad(), FlopCounterMode(display=False) as fc:
        enc.z(rgb, torch.zeros(1, cfg.history, 5))
    return float(fc.get_total_flops())


def encoder_traffic_bytes(cfg, batch: int) -> float:
    """Modelled HBM bytes of one encoder call: the uint8 frames once, and per layer and token four passes over
    the float32 residual stream (read and write around attention and around the MLP) plus one write and
    one read of the bf16 qkv, attention output and MLP hidden (3d + d + mlp_ratio d). What a fused pass
    must move at least when the residual stays float32 (as bf16 autocast keeps it)."""
    d, t = cfg.dim, cfg.num_tokens
    per_token_layer = 4 * 4 * d + 2 * 2 * (3 * d + d + int(cfg.mlp_ratio * d))
    frames = cfg.history * 3 * cfg.image_size**2
    return float(batch * (frames + cfg.depth * t * per_token_layer))


def _encode_before(prior, rgb, tactile):
    """The encoder as it ran before the fused path: float normalisation of the frames, Conv2d patch
    embedding, ``nn.TransformerEncoder``'s own forward (nn.MultiheadAttention); bf16 autocast on CUDA."""
    from torch import nn

    from dexmani_warp.prior.encoder import normalize_rgb

    enc = prior.encoder
    with prior._autocast(rgb.device):
        b, h = rgb.shape[:2]
        x = enc.patch_embed(normalize_rgb(rgb).flatten(0, 1))
        x = x.flatten(2).transpose(1, 2).reshape(b, h, -1, enc.cfg.dim)
        x = x + enc.spatial_embed + enc.time_embed[:, None] + enc.modality_embed[0]
        c = tactile.float()[..., None] * enc.tactile_weight + enc.finger_embed
        c = c + enc.time_embed[:, None] + enc.modality_embed[1]
        y = nn.TransformerEncoder.forward(enc.blocks, torch.cat([x.flatten(1, 2), c.flatten(1, 2)], 1))
        return enc.norm(y).mean(1).float()


def bench_vision(args, device, run, env, prior, src: str, out: dict, show: Progress | None = None) -> None:
    import warp as wp

    from dexmani_warp.interop import warp_stream
    from dexmani_warp.rl.frame_history import FrameHistory
    from dexmani_warp.rl.vision import CameraConfig, RobotCamera

    cfg = prior.config
    S, H, N = cfg.image_size, cfg.history, env.num_envs
    res = out.setdefault("vision_ms", {})
    labels = out.setdefault("vision_labels", {})
    show = show or Progress()
    show.vision_header(args.task, args.hand, N, S, H, src)

    def row(key: str, label: str, fn, unit: str = "ms / control step") -> float:
        for _ in range(2):  # warm-up: kernel compile; graphs are recorded by the first or second call
            fn()
        res[key] = run(fn, args.steps)
        labels[key] = label.strip()
        show.vision_row(label, res[key], unit)
        return res[key]

    cam = RobotCamera(env, CameraConfig(), image_size=S)
    row("render", "render, raycast (trace + shade, one graph)", cam.render)
    row("render_launches", "  the same as four launches (no graph)",
        RobotCamera(env, CameraConfig(graph=False), image_size=S).render)  # fmt: skip
    row("raytrace", "  G-buffer trace alone (poses, camera, trace)", cam.raytrace)
    row("shade", "  shading + DR from the G-buffer (Warp kernel)", cam.shade)
    cam.cfg = dataclasses.replace(cam.cfg, shading="torch")
    row("shade_torch", "  shading + DR as torch ops", cam.shade)
    del cam
    if args.sensor:
        sen = RobotCamera(env, CameraConfig(backend="sensor"), image_size=S)
        row("render_sensor", "render, SensorCamera + shading kernel (before)", sen.render)
        row("raytrace_sensor", "  of which raytrace (refit + SensorCamera)", sen.raytrace)

        def refit():  # on torch's stream, as in raytrace(), so the CUDA events time it
            with wp.ScopedStream(warp_stream(device)):
                env.model.bvh_refit_shapes(env.state)

        row("refit_sensor", "    of which the BVH refit", refit)
        for order in args.render_orders:  # Newton's thread order: same image, maybe another speed
            if order != "pixel":
                other = RobotCamera(env, CameraConfig(backend="sensor", render_order=order), image_size=S)
                row(f"raytrace_sensor_{order}", f"  raytrace, render_order={order}", other.raytrace)
                del other
        del sen

    hist = FrameHistory(N, H, S, device)
    frame = torch.randint(0, 256, (N, 3, S, S), dtype=torch.uint8, device=device)
    tac = torch.rand(N, 5, device=device) > 0.5
    reset = torch.rand(N, device=device) < 1.0 / 200  # about one reset per episode length
    row("history_push", "frame history push (ring buffer, 1 launch)", lambda: hist.push(frame, tac, reset))
    old = {"rgb": hist.rgb.clone(), "tac": hist.tactile.clone()}

    def shift():  # the history update this replaced (rl/wrappers.py before the ring buffer)
        rh = torch.cat([old["rgb"][:, 1:], frame[:, None]], 1)
        th = torch.cat([old["tac"][:, 1:], tac.float()[:, None]], 1)
        old["rgb"] = torch.where(reset[:, None, None, None, None], frame[:, None].expand_as(rh), rh)
        old["tac"] = torch.where(reset[:, None, None], tac.float()[:, None].expand_as(th), th)

    row("history_shift", "frame history shift (cat + where, before)", shift)
    old.clear()

    flops, traffic = N * encoder_flops(cfg), encoder_traffic_bytes(cfg, N)
    out["encoder_tflop_per_call"], out["encoder_modelled_gb_per_call"] = flops / 1e12, traffic / 1e9
    show.encoder_cost(flops, traffic)
    rgb, tti = hist.rgb, hist.time_index
    tac_h = hist.tactile

    def enc_row(key: str, label: str, fn) -> None:
        ms = row(key, label, fn, unit="ms / call")
        res[key + "_tflops"], res[key + "_gbps"] = flops / ms / 1e9, traffic / ms / 1e6
        show.encoder_rate(flops / ms / 1e9, traffic / ms / 1e6)

    def encode():
        return prior.encode(rgb, tac_h, time_index=tti)

    ordered = hist.ordered()  # the history oldest first, as the encoder read it before the ring buffer
    enc_row("encoder_before", "encoder as before (float input, MHA)",
            lambda: _encode_before(prior, *ordered))  # fmt: skip
    cuda = device.type == "cuda"
    prior.capture_encoder(False)
    enc_row("encoder_eager", "encoder, eager (fused input, SDPA)", encode)
    if cuda:
        prior.capture_encoder(True)
        enc_row("encoder_eager_graph", "encoder, eager + CUDA graph", encode)
    if "compile" in args.encoder:
        prior.capture_encoder(False)
        t = time.perf_counter()
        prior.compile_encoder()
        encode()  # first call compiles
        res["compile_s"] = time.perf_counter() - t
        show.compile_time(res["compile_s"])
        enc_row("encoder_compiled", "encoder, torch.compile", encode)
        if cuda:
            prior.capture_encoder(True)
            enc_row("encoder_compiled_graph", "encoder, torch.compile + CUDA graph", encode)
    if cuda:
        z_new = prior.encode(rgb, tac_h, time_index=tti)
        z_old = _encode_before(prior, *ordered)
        res["encoder_max_abs_diff_vs_before"] = float((z_new - z_old).abs().max())
        diff = res["encoder_max_abs_diff_vs_before"]
        show.encoder_diff(diff)
    set_encoder(prior, args.encoder, device)  # as the iteration runs use it
