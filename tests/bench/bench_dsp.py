"""The work of bench_dsp.c done the usual numpy/scipy way, timed in CPU seconds.

Tacho threshold crossings with linear sub-sample interpolation, a PCHIP angle curve, a fixed
anti-alias low-pass (8th-order Butterworth, zero phase, cut at the highest analysed order at the
highest speed), cubic-spline resampling at 512 samples per carrier revolution, then per block of
48 carrier revolutions: Hann order spectrum, TSA with regular/residual/difference by FFT masks,
FM4/NA4-style moments, envelope via scipy.signal.hilbert, time statistics, velocity RMS from
16384-sample Hann frames. Prints "cpu_s X". Signal generation is not timed.
usage: /usr/bin/python3 bench_dsp.py [SECONDS]
"""
import sys
import time

import numpy as np
import scipy.interpolate as si
import scipy.signal as ss
import scipy.stats as st

FS = 51200
N_ACC = 4
SPR = 512
REVS = 48
ZR = 65
CPI = 16 / 81  # carrier revolutions per input revolution


def render(dur):
    t = np.arange(int(dur * FS)) / FS
    rpm0, rpm1 = 600.0, 1200.0
    th = (rpm0 * t + 0.5 * (rpm1 - rpm0) / dur * t * t) / 60
    tc = th * CPI
    rng = np.random.default_rng(1)
    a = (2 * (1 + 0.2 * np.cos(2 * np.pi * 3 * tc)) * np.sin(2 * np.pi * 65 * tc)
         + 0.7 * np.sin(2 * np.pi * 130 * tc) + 0.2 * np.sin(2 * np.pi * 12.1875 * tc)
         + 0.3 * rng.standard_normal(t.size))
    acc = np.stack([a * (1 + 0.1 * c) for c in range(N_ACC)]).astype(np.float32)
    tacho = (2.5 + 2.5 * np.clip(3 * np.sin(2 * np.pi * th), -1, 1)).astype(np.float32)
    return acc, tacho


def analyse(acc, tacho):
    # tacho: upward crossings of 2.5 V, linear interpolation between the two samples
    above = tacho > 2.5
    i = np.flatnonzero(~above[:-1] & above[1:])
    tp = (i + (2.5 - tacho[i]) / (tacho[i + 1] - tacho[i])) / FS
    theta = np.arange(tp.size) * CPI
    t_of_theta = si.PchipInterpolator(theta, tp)
    speed = np.diff(theta) / np.diff(tp)
    # fixed anti-alias at the highest order at the highest speed
    fc = 230 * speed.max()
    sos = ss.butter(8, fc / (FS / 2), output="sos")
    y = ss.sosfiltfilt(sos, acc, axis=1)
    grid = np.arange(theta[1], theta[-2], 1 / SPR)
    tg = t_of_theta(grid)
    t = np.arange(acc.shape[1]) / FS
    yo = si.CubicSpline(t, y, axis=1)(tg)
    n_blocks = yo.shape[1] // (REVS * SPR)
    win = np.hanning(REVS * SPR)
    out = []
    for b in range(n_blocks):
        blk = yo[:, b * REVS * SPR:(b + 1) * REVS * SPR]
        spec = 2 * np.abs(np.fft.rfft(blk * win, axis=1)) / win.sum()
        tsa = blk.reshape(N_ACC, REVS, SPR).mean(axis=1)
        f = np.fft.rfft(tsa, axis=1)
        keep = np.zeros(SPR // 2 + 1, bool)
        keep[1:3] = True
        keep[ZR::ZR] = True
        reg = keep.copy()
        reg[ZR - 1::ZR] = True
        reg[ZR + 1::ZR] = True
        res = np.fft.irfft(np.where(keep, 0, f), SPR, axis=1)
        dif = np.fft.irfft(np.where(reg, 0, f), SPR, axis=1)
        fm4 = st.kurtosis(dif, axis=1, fisher=False)
        na4 = st.kurtosis(res, axis=1, fisher=False)
        env = np.abs(ss.hilbert(blk, axis=1))
        envspec = 2 * np.abs(np.fft.rfft((env - env.mean(axis=1, keepdims=True)) * win,
                                         axis=1)) / win.sum()
        seg = acc[:, int(tp[0] * FS):int(tp[-1] * FS)]
        rms = np.sqrt(np.mean(seg.astype(np.float64) ** 2, axis=1))
        kurt = st.kurtosis(seg, axis=1, fisher=False)
        nfr = seg.shape[1] // 16384
        fr = seg[:, :nfr * 16384].reshape(N_ACC, nfr, 16384) * np.hanning(16384)
        va = 2 * np.abs(np.fft.rfft(fr, axis=2)) / (16384 / 2)
        fq = np.fft.rfftfreq(16384, 1 / FS)
        band = (fq >= 10) & (fq <= 1000)
        vel = np.sqrt(np.mean(np.sum((va[:, :, band] / (2 * np.pi * fq[band])) ** 2, axis=2)
                              / 3, axis=1))
        out.append((spec[:, ZR * REVS], fm4, na4, envspec[:, 3 * REVS], rms, kurt, vel))
    return out


def main():
    dur = float(sys.argv[1]) if len(sys.argv) > 1 else 60
    acc, tacho = render(dur)
    t0 = time.process_time()
    out = analyse(acc, tacho)
    cpu = time.process_time() - t0
    print(f"bench_dsp.py: numpy {np.__version__}, scipy {__import__('scipy').__version__}, "
          f"{len(out)} blocks, mesh line {out[0][0][0]:.3f} m/s^2")
    print(f"cpu_s {cpu:.4f}")


if __name__ == "__main__":
    main()
