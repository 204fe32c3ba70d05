"""The work of bench_dsp.c done the usual numpy/scipy way, timed in CPU seconds.

Two pipelines on the same signal (4 accelerometers and a once-per-revolution input tacho at
51.2 kHz, a run-up from 600 to 1200 rpm), each timed with time.process_time around the
computation alone (the interpreter, the imports and the signal generation are not timed;
best of two runs, so that first-touch page faults do not count):

minimal  what the issue calls the minimal order-tracking pipeline: tacho crossings with
         linear sub-sample interpolation, a PCHIP angle curve, a fixed anti-alias low-pass
         (8th-order Butterworth, zero phase, at 1.25 x the highest analysed order at the
         highest speed), the filtered signal kept at every q-th sample (q the largest that
         leaves 2.56 samples per cycle of the cutoff), cubic-spline resampling at 512
         samples per carrier revolution, and per block of 48 carrier revolutions its Hann
         order spectrum. No TSA, no envelope, no metrics, no velocity.
full     that, plus per block what gearwatch's analysis does (analysis.h): the time
         statistics of the block's own time samples (rms, peak, crest, kurtosis), the
         velocity RMS 10-1000 Hz and the frequency spectrum from the 16384-sample Hann frames
         inside the block, the rectangular order spectrum, the TSA over 48 revolutions with
         its regular, residual and difference signals and their metrics (FM0, FM4, NA4,
         M6A, M8A, energy ratio), the envelope (FFT band-pass from half the mesh order to
         the highest order, analytic signal, its Hann spectrum). Left out: the sideband
         families and the top lines (a few hundred look-ups in the spectra gearwatch reads
         at the end), the order map and the levels every second (bench_dsp.c does not run
         them in C either).

Prints "cpu_s_minimal X" and "cpu_s_full Y".
usage: /usr/bin/python3 bench_dsp.py [SECONDS]
"""
import sys
import time

import numpy as np
import scipy.interpolate as si
import scipy.signal as ss

FS = 51200
N_ACC = 4
SPR = 512
REVS = 48
ZR = 65
CPI = 16 / 81  # carrier revolutions per input revolution
MAX_ORDER = 200  # carrier orders
VFRAME = 16384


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


def track(acc, tacho):
    """tacho, angle curve, anti-alias, resampling: the angle-domain signal and its times"""
    above = tacho > 2.5
    i = np.flatnonzero(~above[:-1] & above[1:])
    tp = (i + (2.5 - tacho[i]) / (tacho[i + 1] - tacho[i])) / FS
    theta = np.arange(tp.size) * CPI
    t_of_theta = si.PchipInterpolator(theta, tp)
    speed = np.diff(theta) / np.diff(tp)  # carrier rev/s
    fc = 1.25 * MAX_ORDER * speed.max()
    sos = ss.butter(8, fc / (FS / 2), output="sos")
    y = ss.sosfiltfilt(sos, acc, axis=1)
    q = max(1, int(FS / (2.56 * fc)))
    yq = y[:, ::q]
    grid = np.arange(theta[1], theta[-2], 1 / SPR)
    tg = t_of_theta(grid)
    yo = si.CubicSpline(np.arange(yq.shape[1]) * q / FS, yq, axis=1)(tg)
    return yo, tg


def minimal(acc, tacho):
    yo, _ = track(acc, tacho)
    n = REVS * SPR
    win = np.hanning(n + 1)[:-1]
    out = []
    for b in range(yo.shape[1] // n):
        blk = yo[:, b * n:(b + 1) * n]
        out.append(2 * np.abs(np.fft.rfft(blk * win, axis=1)) / win.sum())
    return out


def moments(x):
    """rms, peak, crest, kurtosis along the last axis"""
    x = x.astype(np.float64)
    rms = np.sqrt(np.mean(x * x, axis=-1))
    peak = np.max(np.abs(x), axis=-1)
    c = x - x.mean(axis=-1, keepdims=True)
    c2 = np.mean(c * c, axis=-1)
    return rms, peak, peak / rms, np.mean(c ** 4, axis=-1) / c2 ** 2


def full(acc, tacho):
    yo, tg = track(acc, tacho)
    n = REVS * SPR
    win = np.hanning(n + 1)[:-1]
    vwin = np.hanning(VFRAME + 1)[:-1]
    fq = np.fft.rfftfreq(VFRAME, 1 / FS)
    band = (fq >= 10) & (fq <= 1000)
    nb = SPR // 2 + 1
    keep = np.zeros(nb, bool)
    keep[1:3] = True
    keep[ZR::ZR] = True
    reg = keep.copy()
    for k in (1, 2, 3):
        reg[ZR - k::ZR] = True
        reg[ZR + k::ZR] = True
    bins = np.arange(n // 2 + 1) / REVS
    env_band = (bins >= 0.5 * ZR) & (bins <= MAX_ORDER)
    out = []
    for b in range(yo.shape[1] // n):
        blk = yo[:, b * n:(b + 1) * n]
        spec = 2 * np.abs(np.fft.rfft(blk * win, axis=1)) / win.sum()
        rect = 2 * np.abs(np.fft.rfft(blk, axis=1)) / n
        # TSA and its signals
        tsa = blk.reshape(N_ACC, REVS, SPR).mean(axis=1)
        f = np.fft.rfft(tsa, axis=1)
        f[:, 0] = 0
        regular = np.fft.irfft(np.where(reg, f, 0), SPR, axis=1)
        residual = np.fft.irfft(np.where(keep, 0, f), SPR, axis=1)
        difference = np.fft.irfft(np.where(reg, 0, f), SPR, axis=1)
        fm0 = (tsa.max(axis=1) - tsa.min(axis=1)) / np.abs(f[:, ZR::ZR]).sum(axis=1)
        _, _, _, fm4 = moments(difference)
        _, _, _, na4 = moments(residual)
        d = difference - difference.mean(axis=1, keepdims=True)
        m6a = np.mean(d ** 6, axis=1) / np.mean(d ** 2, axis=1) ** 3
        m8a = np.mean(d ** 8, axis=1) / np.mean(d ** 2, axis=1) ** 4
        er = np.sqrt(np.mean(difference ** 2, axis=1) / np.mean(regular ** 2, axis=1))
        # envelope: band-pass and Hilbert in the FFT, the envelope's Hann spectrum
        z = np.zeros((N_ACC, n), complex)
        z[:, :n // 2 + 1] = np.where(env_band, 2 * np.fft.rfft(blk, axis=1), 0)
        env = np.abs(np.fft.ifft(z, axis=1))
        envspec = 2 * np.abs(np.fft.rfft((env - env.mean(axis=1, keepdims=True)) * win,
                                         axis=1)) / win.sum()
        # the block's own time samples: statistics and velocity frames
        seg = acc[:, int(tg[b * n] * FS) + 1:int(tg[(b + 1) * n - 1] * FS) + 1]
        rms, peak, crest, kurt = moments(seg)
        nfr = seg.shape[1] // VFRAME
        fr = seg[:, :nfr * VFRAME].reshape(N_ACC, nfr, VFRAME) * vwin
        pw = (2 * np.abs(np.fft.rfft(fr, axis=2)) / vwin.sum()) ** 2
        freq_amp = np.sqrt(pw.mean(axis=1))
        vel = np.sqrt(np.mean(np.sum(pw[:, :, band] / (2 * np.pi * fq[band]) ** 2, axis=2) / 3,
                              axis=1))
        out.append((spec[:, ZR * REVS], rect[:, ZR * REVS], fm0, fm4, na4, m6a, m8a, er,
                    envspec[:, 3 * REVS], rms, peak, crest, kurt, vel, freq_amp[:, 0]))
    return out


def timed(fn, *args):
    best, res = None, None
    for _ in range(2):
        t0 = time.process_time()
        res = fn(*args)
        c = time.process_time() - t0
        best = c if best is None else min(best, c)
    return best, res


def main():
    dur = float(sys.argv[1]) if len(sys.argv) > 1 else 60
    acc, tacho = render(dur)
    c_min, o_min = timed(minimal, acc, tacho)
    c_full, o_full = timed(full, acc, tacho)
    print(f"bench_dsp.py: numpy {np.__version__}, scipy {__import__('scipy').__version__}, "
          f"{len(o_full)} blocks, mesh line {o_full[0][0][0]:.3f} m/s^2 "
          f"(minimal: {o_min[0][0, ZR * REVS]:.3f})")
    print(f"cpu_s_minimal {c_min:.4f}")
    print(f"cpu_s_full {c_full:.4f}")


if __name__ == "__main__":
    main()
