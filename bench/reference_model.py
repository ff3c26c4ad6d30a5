#!/usr/bin/python3
"""The PyTorch reference of model/'s networks: the oracle the C++ networks are tested against, and
the place for their timing peer.

The classes here are the C++ networks of model/include/bv/model/torch/networks.h written again in
PyTorch (1.13, Debian's python3-torch), with the same module and parameter names (the C++
register_module names: encoder.blocks.0.conv.weight, generator.body.0.rdb1.conv1.weight,
convs.0.weight_orig / weight_u / weight_v, ...), so that a state dict exported from C++ loads here
with load_state_dict(strict=True) and the reverse. LeakyReLU slopes are 0.2 throughout; BatchNorm
uses PyTorch's defaults (eps 1e-5, momentum 0.1, as libtorch); spectral normalisation is
torch.nn.utils.spectral_norm, whose training-mode forward runs one power iteration as the C++
SpectralNormConv2d does.

Command line (run it with /usr/bin/python3, the interpreter that has python3-torch):

  reference_model.py check DIR
      DIR holds one folder per case, written by tests/model/reference_test.cpp:
        module.json      what to build: {"module": NAME, "options": {...}} (a class below, its
                         keyword arguments) or {"module": "SoundToVision" | "PatchDiscriminator",
                         "spec": ModelSpec::toJson()}; "mode": "eval" or "train"
        state.pt         the C++ module's parameters and buffers before the forward
        input.pt         {"x": input}
        output.pt        the C++ outputs: {"out": ...} or {"depth": ..., "grayscale": ...}
        state_after.pt   parameters and buffers after the forward (train mode moves the BatchNorm
                         running statistics and the spectral norm's u and v)
      The reference loads state.pt, runs the same forward in the same mode, and compares every
      output and every after-forward tensor: max |cpp - py| / max |py| per tensor must be <= 1e-4.
      It also checks that the comparison can fail (one perturbed weight must move the outputs far
      beyond the tolerance), and, for the opposite direction, writes py_state.pt / py_output.pt /
      py_state_after.pt from a module initialised here, which the C++ test loads and compares.
      Exit status 0 when every case agrees, 1 otherwise.

A timing peer ("bench") belongs beside check: build_module() builds any network from its
description, run_forward() runs it in a mode; time those.
"""

import argparse
import json
import math
import os
import pickle
import sys
import types

import torch
import torch.nn as nn
import torch.nn.functional as F

LEAKY_SLOPE = 0.2
TOLERANCE = 1e-4  # max |cpp - py| / max |py| per tensor (see compare_tensors)


def lrelu(x):
    return F.leaky_relu(x, LEAKY_SLOPE)


# ---- blocks and audio encoders ------------------------------------------------------------------

class ConvBnAct(nn.Module):
    """Conv2d + BatchNorm2d + LeakyReLU(0.2): BatVision's encode block."""

    def __init__(self, in_channels, out_channels, kernel_size, stride=1, padding=0):
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, kernel_size, stride=stride, padding=padding)
        self.bn = nn.BatchNorm2d(out_channels)

    def forward(self, x):
        return lrelu(self.bn(self.conv(x)))


class TemporalEncoder(nn.Module):
    """Waveform / GCC-PHAT encoder: [B, C, N] -> [B, channels[-1]]; 1 x k_i convolutions along time."""

    def __init__(self, in_channels=2, channels=(64, 64, 128, 256, 512, 512, 512, 1024),
                 kernels=(228, 128, 64, 32, 16, 8, 4, 3), strides=(2, 3, 3, 3, 3, 3, 3, 3)):
        super().__init__()
        assert len(channels) == len(kernels) == len(strides) and len(channels) > 0
        self.in_channels = in_channels
        self.blocks = nn.ModuleList()
        c = in_channels
        for out, k, s in zip(channels, kernels, strides):
            self.blocks.append(ConvBnAct(c, out, (1, k), stride=(1, s), padding=(0, k // 2)))
            c = out
        self.latent_dim = channels[-1]

    def forward(self, audio):
        x = audio.unsqueeze(2)  # [B, C, 1, N]
        for block in self.blocks:
            x = block(x)
        return x.mean(dim=(2, 3))


def _conv_out(size, kernel, stride, padding):
    return (size + 2 * padding - kernel) // stride + 1


class SpectrogramEncoder(nn.Module):
    """Spectrogram encoder: [B, C, F, T] -> [B, latent_dim]; 3x3 ConvBnAct blocks, then two Linear."""

    def __init__(self, in_channels=2, bins=257, frames=201,
                 channels=(32, 64, 128, 256, 512, 512, 1024, 1024), frequency_only_strides=3,
                 latent_dim=1024):
        super().__init__()
        self.blocks = nn.ModuleList()
        c, h, w = in_channels, bins, frames
        for i, out in enumerate(channels):
            stride_w = 1 if i < frequency_only_strides else 2
            self.blocks.append(ConvBnAct(c, out, 3, stride=(2, stride_w), padding=1))
            h = _conv_out(h, 3, 2, 1)
            w = _conv_out(w, 3, stride_w, 1)
            c = out
        self.flat_size = h * w * c
        self.fc1 = nn.Linear(self.flat_size, latent_dim)
        self.fc2 = nn.Linear(latent_dim, latent_dim)
        self.latent_dim = latent_dim

    def forward(self, audio):
        x = audio
        for block in self.blocks:
            x = block(x)
        x = lrelu(self.fc1(x.flatten(1)))
        return lrelu(self.fc2(x))


# ---- generators ---------------------------------------------------------------------------------

def _conv3(in_channels, out_channels):
    return nn.Conv2d(in_channels, out_channels, 3, padding=1)


def _doublings(start, end):
    """log2(end / start) when end is start times a power of two (>= 1), else -1."""
    if start <= 0 or end < start:
        return -1
    n = 0
    while start < end:
        start *= 2
        n += 1
    return n if start == end else -1


class DenseBlock(nn.Module):
    """ESRGAN's residual dense block: x + scale * conv5(cat(x, x1..x4))."""

    def __init__(self, nf, gc, residual_scale=0.2):
        super().__init__()
        self.residual_scale = residual_scale
        self.conv1 = _conv3(nf, gc)
        self.conv2 = _conv3(nf + gc, gc)
        self.conv3 = _conv3(nf + 2 * gc, gc)
        self.conv4 = _conv3(nf + 3 * gc, gc)
        self.conv5 = _conv3(nf + 4 * gc, nf)

    def forward(self, x):
        x1 = lrelu(self.conv1(x))
        x2 = lrelu(self.conv2(torch.cat((x, x1), 1)))
        x3 = lrelu(self.conv3(torch.cat((x, x1, x2), 1)))
        x4 = lrelu(self.conv4(torch.cat((x, x1, x2, x3), 1)))
        x5 = self.conv5(torch.cat((x, x1, x2, x3, x4), 1))
        return x5 * self.residual_scale + x


class Rrdb(nn.Module):
    """Residual-in-residual dense block: x + scale * rdb3(rdb2(rdb1(x)))."""

    def __init__(self, nf, gc, residual_scale=0.2):
        super().__init__()
        self.residual_scale = residual_scale
        self.rdb1 = DenseBlock(nf, gc, residual_scale)
        self.rdb2 = DenseBlock(nf, gc, residual_scale)
        self.rdb3 = DenseBlock(nf, gc, residual_scale)

    def forward(self, x):
        return self.rdb3(self.rdb2(self.rdb1(x))) * self.residual_scale + x


class RrdbGenerator(nn.Module):
    """The seed's generator: latent -> (depth, grayscale), each [B, 1, output_size, output_size]."""

    def __init__(self, latent_dim=1024, low_res=32, output_size=128, nf=64, gc=32, blocks=8,
                 residual_scale=0.2):
        super().__init__()
        stages = _doublings(low_res, output_size)
        assert stages >= 0, "output size must be the low resolution times a power of two"
        self.low_res = low_res
        self.fc = nn.Linear(latent_dim, low_res * low_res)
        self.conv_first = _conv3(1, nf)
        self.body = nn.ModuleList([Rrdb(nf, gc, residual_scale) for _ in range(blocks)])
        self.conv_body = _conv3(nf, nf)
        self.ups = nn.ModuleList([_conv3(nf, nf) for _ in range(stages)])
        self.depth_hr = _conv3(nf, nf)
        self.depth_out = _conv3(nf, 1)
        self.gray_hr = _conv3(nf, nf)
        self.gray_out = _conv3(nf, 1)

    def forward(self, latent):
        x = lrelu(self.fc(latent)).view(-1, 1, self.low_res, self.low_res)
        first = self.conv_first(x)
        trunk = first
        for block in self.body:
            trunk = block(trunk)
        x = first + self.conv_body(trunk)
        for up in self.ups:
            x = F.interpolate(x, scale_factor=2, mode="nearest")
            x = lrelu(up(x))
        return self.depth_out(lrelu(self.depth_hr(x))), self.gray_out(lrelu(self.gray_hr(x)))


class UNetGenerator(nn.Module):
    """BatVision's U-Net on the latent as a [B, 1, r, r] image (r^2 = latent_dim)."""

    def __init__(self, latent_dim=1024, output_size=128, width=64, levels=4):
        super().__init__()
        side = int(round(math.sqrt(latent_dim)))
        assert side * side == latent_dim and levels >= 1 and side % (1 << levels) == 0
        stages = _doublings(side, output_size)
        assert stages >= 0
        self.side = side
        self.levels = levels

        def w(level):
            return width * min(1 << level, 4)

        def cba(i, o):
            return ConvBnAct(i, o, 3, padding=1)

        self.down = nn.ModuleList([cba(1, w(0)), cba(w(0), w(0))])
        for i in range(1, levels):
            self.down.append(cba(w(i - 1), w(i)))
        bottleneck = 2 * w(levels - 1)
        self.down.append(cba(w(levels - 1), bottleneck))
        self.upconv = nn.ModuleList()
        self.upmix = nn.ModuleList()
        c = bottleneck
        for i in range(levels - 1, -1, -1):
            self.upconv.append(nn.ConvTranspose2d(c, w(i), 4, stride=2, padding=1))
            self.upmix.append(cba(2 * w(i), w(i)))
            c = w(i)
        self.extra = nn.ModuleList()
        for _ in range(stages):
            self.extra.append(nn.ConvTranspose2d(c, width, 4, stride=2, padding=1))
            self.extra.append(cba(width, width))
            c = width
        self.depth_out = nn.Conv2d(c, 1, 1)
        self.gray_out = nn.Conv2d(c, 1, 1)

    def forward(self, latent):
        x = latent.reshape(-1, 1, self.side, self.side)
        x = self.down[1](self.down[0](x))
        skips = [x]
        for i in range(1, self.levels + 1):
            x = F.max_pool2d(x, 2, stride=2)
            x = self.down[i + 1](x)
            if i < self.levels:
                skips.append(x)
        for j in range(self.levels):
            x = self.upconv[j](x)
            x = self.upmix[j](torch.cat((x, skips[self.levels - 1 - j]), 1))
        for k in range(0, len(self.extra), 2):
            x = self.extra[k + 1](self.extra[k](x))
        return self.depth_out(x), self.gray_out(x)


class DirectGenerator(nn.Module):
    """BatVision's direct upsampler: [B, L, 1, 1] -> 4x4 -> doublings to output_size."""

    def __init__(self, latent_dim=1024, output_size=128, channels=(512, 512, 256, 128, 128, 64)):
        super().__init__()
        stages = _doublings(4, output_size)
        assert stages >= 0 and len(channels) == stages + 1
        self.up = nn.ModuleList()
        self.bn = nn.ModuleList()
        self.mix = nn.ModuleList()
        c = latent_dim
        for i, out in enumerate(channels):
            if i == 0:
                self.up.append(nn.ConvTranspose2d(c, out, 4, stride=1, padding=0))
            else:
                self.up.append(nn.ConvTranspose2d(c, out, 4, stride=2, padding=1))
            self.bn.append(nn.BatchNorm2d(out))
            self.mix.append(ConvBnAct(out, out, 3, padding=1))
            c = out
        self.depth_out = nn.Conv2d(c, 1, 1)
        self.gray_out = nn.Conv2d(c, 1, 1)

    def forward(self, latent):
        x = latent.reshape(latent.size(0), -1, 1, 1)
        for up, bn, mix in zip(self.up, self.bn, self.mix):
            x = mix(lrelu(bn(up(x))))
        return self.depth_out(x), self.gray_out(x)


# ---- discriminator ------------------------------------------------------------------------------

class PatchDiscriminator(nn.Module):
    """pix2pix's PatchGAN; norm "spectral" (the seed's: every conv spectral-normalised, with bias) or
    "batch" (BatVision's: BatchNorm after the middle convs, which then have no bias)."""

    def __init__(self, in_channels=1, ndf=64, layers=3, norm="spectral"):
        super().__init__()
        assert norm in ("spectral", "batch") and layers >= 1
        self.spectral = norm == "spectral"
        self.convs = nn.ModuleList()
        self.norms = nn.ModuleList()

        def add(i, o, stride, normalised):
            conv = nn.Conv2d(i, o, 4, stride=stride, padding=1, bias=self.spectral or not normalised)
            self.convs.append(nn.utils.spectral_norm(conv) if self.spectral else conv)
            if not self.spectral and normalised:
                self.norms.append(nn.BatchNorm2d(o))

        add(in_channels, ndf, 2, False)
        width = ndf
        for i in range(1, layers):
            out = ndf * min(1 << i, 8)
            add(width, out, 2, True)
            width = out
        out = ndf * min(1 << layers, 8)
        add(width, out, 1, True)
        add(out, 1, 1, False)

    def forward(self, depth):
        x = depth
        last = len(self.convs) - 1
        for i, conv in enumerate(self.convs):
            x = conv(x)
            if i == last:
                break
            if not self.spectral and i > 0:
                x = self.norms[i - 1](x)
            x = lrelu(x)
        return x


# ---- the whole generator side -------------------------------------------------------------------

class SoundToVision(nn.Module):
    """Audio encoder + image generator."""

    def __init__(self, encoder, generator, prior_size=0):
        super().__init__()
        self.encoder = encoder
        self.generator = generator
        # ModelSpec's depth_prior: the training split's mean depth image, added to the depth output.
        self.register_buffer("depth_prior", torch.zeros(1, 1, prior_size, prior_size) if prior_size > 0 else None)

    def forward(self, audio):
        depth, gray = self.generator(self.encoder(audio))
        if self.depth_prior is not None:
            depth = depth + self.depth_prior
        return depth, gray


def build_from_spec(spec):
    """SoundToVision from the JSON of ModelSpec::toJson() (a dict), as buildSoundToVision does."""
    shape = spec["input_shape"]
    if spec["input"] == "spectrogram":
        assert len(shape) == 3
        encoder = SpectrogramEncoder(in_channels=shape[0], bins=shape[1], frames=shape[2],
                                     channels=spec["spectrogram_channels"],
                                     latent_dim=spec["latent_dim"])
        latent = spec["latent_dim"]
    else:
        assert len(shape) == 2
        encoder = TemporalEncoder(in_channels=shape[0], channels=spec["encoder_channels"],
                                  kernels=spec["encoder_kernels"], strides=spec["encoder_strides"])
        latent = spec["encoder_channels"][-1]
    arch = spec["arch"]
    if arch == "rrdb":
        generator = RrdbGenerator(latent_dim=latent, low_res=spec["rrdb_low_res"],
                                  output_size=spec["output_size"], nf=spec["rrdb_nf"],
                                  gc=spec["rrdb_gc"], blocks=spec["rrdb_blocks"])
    elif arch == "unet":
        generator = UNetGenerator(latent_dim=latent, output_size=spec["output_size"],
                                  width=spec["unet_width"], levels=spec["unet_levels"])
    elif arch == "direct":
        generator = DirectGenerator(latent_dim=latent, output_size=spec["output_size"],
                                    channels=spec["direct_channels"])
    else:
        raise ValueError("unknown arch " + repr(arch))
    return SoundToVision(encoder, generator, spec["output_size"] if spec.get("depth_prior", False) else 0)


def build_discriminator(spec):
    """PatchDiscriminator from the JSON of ModelSpec::toJson(), as buildDiscriminator does."""
    return PatchDiscriminator(in_channels=1, ndf=spec["disc_ndf"], layers=spec["disc_layers"],
                              norm=spec["disc_norm"])


CLASSES = {cls.__name__: cls for cls in (
    TemporalEncoder, SpectrogramEncoder, DenseBlock, Rrdb, RrdbGenerator, UNetGenerator,
    DirectGenerator, PatchDiscriminator)}


def build_module(desc):
    """A network from a description: {"module": NAME, "options": {...}} or {"module":
    "SoundToVision" | "PatchDiscriminator", "spec": ModelSpec JSON}."""
    name = desc["module"]
    if "spec" in desc:
        if name == "SoundToVision":
            return build_from_spec(desc["spec"])
        if name == "PatchDiscriminator":
            return build_discriminator(desc["spec"])
        raise ValueError("no spec builder for " + name)
    return CLASSES[name](**desc.get("options", {}))


def run_forward(module, inputs, mode):
    """Sets the mode, runs the forward on inputs["x"]; returns the outputs as a dict of tensors,
    named as the C++ test names them ("out", or "depth" and "grayscale" for generators)."""
    module.train(mode == "train")
    with torch.set_grad_enabled(mode == "train"):
        out = module(inputs["x"])
    if isinstance(out, tuple):
        depth, gray = out
        return {"depth": depth.detach(), "grayscale": gray.detach()}
    return {"out": out.detach()}


def state_of(module):
    """Parameters and buffers, detached copies (the keys of C++'s named_parameters/named_buffers)."""
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


# ---- check --------------------------------------------------------------------------------------

def compare_tensors(cpp, ref):
    """max |cpp - ref| / max |ref|. Relative to the tensor's largest magnitude, not elementwise:
    float32 rounding in a convolution or BatchNorm is proportional to the magnitudes summed, not to
    the element's own value, and elementwise ratios blow up where an output crosses zero
    (LeakyReLU, centred BatchNorm outputs). Integer tensors (num_batches_tracked) must be equal
    (0 or inf)."""
    if tuple(cpp.shape) != tuple(ref.shape):
        return math.inf
    if not ref.is_floating_point():
        return 0.0 if torch.equal(cpp, ref) else math.inf
    cpp = cpp.double()
    ref = ref.double()
    scale = ref.abs().max().item() if ref.numel() else 0.0
    diff = (cpp - ref).abs().max().item() if ref.numel() else 0.0
    if scale == 0.0:
        return 0.0 if diff == 0.0 else math.inf
    return diff / scale


def _load(path):
    return torch.load(path, map_location="cpu")


class _CppPickler(pickle._Pickler):  # pylint: disable=protected-access
    """libtorch 1.13's unpickler (torch::pickle_load) knows SETITEMS but not SETITEM, which Python's
    pickler writes for a dict of one entry ({"out": tensor}): always write MARK ... SETITEMS."""

    def _batch_setitems(self, items):
        items = list(items)
        if not items:
            return
        self.write(pickle.MARK)
        for k, v in items:
            self.save(k)
            self.save(v)
        self.write(pickle.SETITEMS)


_cpp_pickle = types.ModuleType("bv_cpp_pickle")
_cpp_pickle.Pickler = _CppPickler


def save_for_cpp(tensors, path):
    """torch.save of a dict of tensors that torch::pickle_load reads."""
    torch.save(dict(tensors), path, pickle_module=_cpp_pickle)


def _calibrate_norms(module, calibration_input):
    """Random BatchNorm affine parameters, running statistics equal to one training batch's and
    spectral-norm u, v after one power iteration, as the C++ test's calibrateNorms does (see there
    why)."""
    norms = [m for m in module.modules() if isinstance(m, nn.BatchNorm2d)]
    with torch.no_grad():
        for m in norms:
            m.weight.copy_(torch.rand(m.weight.shape) + 0.5)
            m.bias.copy_(torch.randn(m.bias.shape) * 0.1)
            m.momentum = 1.0
        module.train(True)
        module(calibration_input)
        for m in norms:
            m.momentum = 0.1


def check_case(case_dir, report):
    """Compares one case; returns its worst relative error (inf on a structural mismatch)."""
    name = os.path.basename(case_dir.rstrip("/"))
    with open(os.path.join(case_dir, "module.json")) as f:
        desc = json.load(f)
    mode = desc["mode"]
    state = _load(os.path.join(case_dir, "state.pt"))
    inputs = _load(os.path.join(case_dir, "input.pt"))
    cpp_out = _load(os.path.join(case_dir, "output.pt"))
    cpp_after = _load(os.path.join(case_dir, "state_after.pt"))

    module = build_module(desc)
    ref_keys = set(module.state_dict().keys())
    if ref_keys != set(state.keys()):
        report("%s: the parameter names differ; only in C++: %s; only in Python: %s" % (
            name, sorted(set(state.keys()) - ref_keys), sorted(ref_keys - set(state.keys()))))
        return math.inf
    module.load_state_dict(state, strict=True)
    ref_out = run_forward(module, inputs, mode)
    ref_after = state_of(module)

    worst = 0.0
    rows = []
    for group, cpp_d, ref_d in (("out", cpp_out, ref_out), ("after", cpp_after, ref_after)):
        if set(cpp_d.keys()) != set(ref_d.keys()):
            report("%s: %s keys differ: C++ %s, Python %s" % (
                name, group, sorted(cpp_d.keys()), sorted(ref_d.keys())))
            return math.inf
        for key in sorted(ref_d.keys()):
            err = compare_tensors(cpp_d[key], ref_d[key])
            rows.append((group, key, err))
            worst = max(worst, err)
    out_worst = max(e for g, _, e in rows if g == "out")
    after_worst = max((e for g, _, e in rows if g == "after"), default=0.0)
    status = "ok" if worst <= TOLERANCE else "MISMATCH"
    report("%-34s %-5s outputs %.3e  state after forward %.3e  %s" % (
        name, mode, out_worst, after_worst, status))
    for group, key, err in rows:
        if err > TOLERANCE or group == "out":
            report("    %-5s %-44s %.3e%s" % (group, key, err, "" if err <= TOLERANCE else "  > 1e-4"))

    # The comparison can fail: one perturbed weight must move the outputs well beyond the tolerance.
    perturbed = {k: v.clone() for k, v in state.items()}
    first = next(k for k, _ in module.named_parameters())
    flat = perturbed[first].view(-1)
    flat[0] += 0.5 * (flat.abs().max() + 1e-3)
    blind = build_module(desc)
    blind.load_state_dict(perturbed, strict=True)
    moved = max(compare_tensors(v, ref_out[k]) for k, v in run_forward(blind, inputs, mode).items())
    report("    perturbing %s[0] moves the outputs by %.3e" % (first, moved))
    if not moved > 10 * TOLERANCE:
        report("%s: perturbing %s[0] moved the outputs by only %.3e: the check is blind" % (
            name, first, moved))
        worst = math.inf

    # The opposite direction: a module initialised here, for the C++ test to load and compare.
    torch.manual_seed(20240601)
    own = build_module(desc)
    x = inputs["x"]
    _calibrate_norms(own, torch.rand_like(x) if x.min() >= 0 else torch.randn_like(x))
    save_for_cpp(state_of(own), os.path.join(case_dir, "py_state.pt"))
    save_for_cpp(run_forward(own, inputs, mode), os.path.join(case_dir, "py_output.pt"))
    save_for_cpp(state_of(own), os.path.join(case_dir, "py_state_after.pt"))
    return worst


def cmd_check(args):
    cases = sorted(d for d in os.listdir(args.dir) if os.path.isfile(os.path.join(args.dir, d, "module.json")))
    if not cases:
        print("reference_model.py check: no cases under " + args.dir, file=sys.stderr)
        return 1
    torch.set_num_threads(1)  # small modules; one thread keeps the runs cheap and deterministic
    failed = []
    for case in cases:
        try:
            worst = check_case(os.path.join(args.dir, case), print)
        except Exception as e:  # a load or shape error is a failure of this case, not the run
            print("%s: %s: %s" % (case, type(e).__name__, e))
            worst = math.inf
        if not worst <= TOLERANCE:
            failed.append(case)
    if failed:
        print("FAILED (tolerance %.0e): %s" % (TOLERANCE, ", ".join(failed)))
        return 1
    print("all %d cases agree within %.0e" % (len(cases), TOLERANCE))
    return 0


# ---- bench: the timing peer of bench/bench_model.cpp ---------------------------------------------

def training_step(net, disc, opt_g, opt_d, audio, depth, mask, gray, lambda_gan=0.1, gray_weight=1.0):
    """One GAN iteration exactly as model/'s trainingStep: a D update (least squares, the fake
    masked with the valid pixels), then a G update (masked L1 per image + gray L1 + lambda GAN)."""
    fake_depth, fake_gray = net(audio)
    opt_d.zero_grad()
    real = disc(depth)
    fake_score = disc((fake_depth * mask).detach())
    loss_d = 0.5 * (F.mse_loss(real, torch.ones_like(real)) + F.mse_loss(fake_score, torch.zeros_like(fake_score)))
    loss_d.backward()
    opt_d.step()
    opt_g.zero_grad()
    per_image = ((fake_depth - depth).abs() * mask).sum(dim=(1, 2, 3)) / mask.sum(dim=(1, 2, 3)).clamp_min(1.0)
    l1 = per_image.mean()
    l1_gray = (fake_gray - gray).abs().mean()
    score = disc(fake_depth * mask)
    loss_g = l1 + gray_weight * l1_gray + lambda_gan * F.mse_loss(score, torch.ones_like(score))
    loss_g.backward()
    opt_g.step()
    return float(loss_g)


def cmd_bench(args):
    """Prints one JSON line per measurement, the same as bv_bench_model."""
    import json
    import time
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    with open(args.spec) as f:
        spec = json.load(f)
    net = build_from_spec(spec)
    disc = build_discriminator(spec)
    opt_g = torch.optim.Adam(net.parameters(), lr=1e-4, betas=(0.5, 0.999))
    opt_d = torch.optim.Adam(disc.parameters(), lr=1e-4, betas=(0.5, 0.999))
    size = spec["output_size"]
    shape = spec["input_shape"]
    for b in [int(x) for x in args.batches.split(",")]:
        audio = torch.randn(b, *shape)
        depth = torch.rand(b, 1, size, size)
        mask = (torch.rand(b, 1, size, size) < 0.78).float()
        gray = torch.rand(b, 1, size, size)
        net.train()
        disc.train()
        training_step(net, disc, opt_g, opt_d, audio, depth, mask, gray)  # warm-up
        times = []
        for _ in range(args.reps):
            t0 = time.perf_counter()
            training_step(net, disc, opt_g, opt_d, audio, depth, mask, gray)
            times.append(time.perf_counter() - t0)
        print(json.dumps({"what": "train_step", "batch": b, "seconds": min(times),
                          "mean_seconds": sum(times) / len(times)}), flush=True)
    if os.environ.get("BV_BENCH_BREAKDOWN"):
        audio = torch.randn(16, *shape)
        depth = torch.rand(16, 1, size, size)
        net.train()
        disc.train()
        for _ in range(3):
            t0 = time.perf_counter()
            fake_depth, fake_gray = net(audio)
            fwd = time.perf_counter() - t0
            t0 = time.perf_counter()
            ((fake_depth - depth).abs().mean() + fake_gray.abs().mean()).backward()
            bwd = time.perf_counter() - t0
            t0 = time.perf_counter()
            opt_g.step()
            opt = time.perf_counter() - t0
            t0 = time.perf_counter()
            disc(depth).pow(2).mean().backward()
            dis = time.perf_counter() - t0
            print(json.dumps({"what": "breakdown", "forward_g": fwd, "backward_g": bwd, "adam_g": opt,
                              "disc_fwd_bwd": dis}), flush=True)
    net.eval()
    with torch.no_grad():
        audio = torch.randn(1, *shape)
        net(audio)
        times = []
        for _ in range(3 * args.reps):
            t0 = time.perf_counter()
            net(audio)
            times.append(time.perf_counter() - t0)
    print(json.dumps({"what": "inference_per_sample", "batch": 1, "seconds": min(times)}), flush=True)
    return 0


def load_run(run_dir, which="best"):
    """The generator side of a batvision run folder as a PyTorch module in eval mode: built from
    <run>/model.json (ModelSpec) with <run>/<which>.weights.pt loaded strictly."""
    import json
    with open(os.path.join(run_dir, "model.json")) as f:
        spec = json.load(f)
    net = build_from_spec(spec)
    state = torch.load(os.path.join(run_dir, which + ".weights.pt"))
    net.load_state_dict(state, strict=True)
    net.eval()
    return net, spec


def cmd_load(args):
    """Loads a run's weights and runs one forward on silence: a check that they open in PyTorch."""
    net, spec = load_run(args.run)
    with torch.no_grad():
        depth, gray = net(torch.zeros(1, *spec["input_shape"]))
    params = sum(p.numel() for p in net.parameters())
    print(f"{args.run}: {spec['arch']} + {spec['input']}, {params} parameters; depth {tuple(depth.shape)}, "
          f"grayscale {tuple(gray.shape)}")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="compare the C++ networks' exported cases with this reference")
    p.add_argument("dir")
    p.set_defaults(func=cmd_check)
    l = sub.add_parser("load", help="load a run folder's best.weights.pt into the reference network")
    l.add_argument("run")
    l.set_defaults(func=cmd_load)
    b = sub.add_parser("bench", help="time a training iteration and inference (the peer of bv_bench_model)")
    b.add_argument("--spec", required=True, help="ModelSpec JSON (bv_bench_model --spec-out writes it)")
    b.add_argument("--threads", type=int, default=2)
    b.add_argument("--reps", type=int, default=3)
    b.add_argument("--batches", default="16,4")
    b.set_defaults(func=cmd_bench)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
