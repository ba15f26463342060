#!/usr/bin/python3
"""The scipy baseline of gonio-bench-fit: a BRDF fit as a lab would write it.

    /usr/bin/python3 bench/scipy_fit_baseline.py DATA.bin MODEL RESULT.txt
    /usr/bin/python3 bench/scipy_fit_baseline.py --eval DATA.bin MODEL P1,P2,P3[,P4] VALUES.bin

DATA.bin is the file gonio-bench-fit writes and gonio's own fit reads (fit_bench_data.h):
the 8 bytes b"GONIOFB1", the sample counts n_fit and n_held as little-endian uint64, then
n_fit rows and n_held rows of 7 little-endian float64 each: w_i (x, y, z), w_o (x, y, z) as
unit vectors in the sample frame, and the BRDF in 1/sr (measured for the fit rows, the true
value for the held-out rows, which this script never reads in a fit).

MODEL is lambert+LOBE with LOBE ggx, beckmann or blinn_phong, or ggx or beckmann with a
Fresnel suffix, _schlick or _dielectric (lambert+ggx_schlick, lambert+beckmann_dielectric).
The formulas are written here from the papers, in the textbook form with angles (not
gonio's code):
  Lambert          rho / pi
  Cook-Torrance    ks F D(h) G1(w_i) G1(w_o) / (4 cos th_i cos th_o)     Walter et al. 2007, eq. 20, 23
                   F = F(c_d), c_d = w_i . h; F = 1 without a suffix
  GGX              D = a^2 / (pi cos^4 th_h (a^2 + tan^2 th_h)^2)        Walter et al. 2007, eq. 33
                   G1 = 2 / (1 + sqrt(1 + a^2 tan^2 th_v))               eq. 34
  Beckmann         D = exp(-tan^2 th_h / a^2) / (pi a^2 cos^4 th_h)      eq. 25
                   G1 = 1 / (1 + Lambda), Lambda = (erf(b) - 1)/2 + exp(-b^2)/(2 b sqrt(pi)),
                   b = 1 / (a tan th_v)                                  eq. 25 and sec. 5.1 (exact form)
  Blinn-Phong      ks (n + 8) / (8 pi) cos^n th_h     Blinn 1977; Akenine-Moller et al. 2008, sec. 7.6
  Schlick          F = f0 + (1 - f0) (1 - c_d)^5                         Schlick 1994
  dielectric       F = (g - c)^2 / (2 (g + c)^2) * (1 + (c (g + c) - 1)^2 / (c (g - c) + 1)^2),
                   g = sqrt(eta^2 - 1 + c^2), c = c_d                    Walter et al. 2007, eq. 22
The parameter vector is gonio's order: rho, ks, alpha (or n), then f0 or eta.

The fit: scipy.optimize.least_squares on the log residuals log(eps + m) - log(eps + f)
(Low et al. 2012), vectorised numpy, with the settings in SETTINGS below (gonio-bench-fit
copies them into its report). Parameters: rho and ks as they are with the bound >= 0,
the width (alpha or n) as its logarithm within gonio's domain, f0 or eta as they are within
their domains. Automatic start, the same information gonio's fitter uses: the width on a
grid of GRID_POINTS values log-spaced over +-2.5 decades around 0.1 (alpha) or 100 (n),
times FRESNEL_GRID values of f0 or eta; for each, rho and ks by non-negative least squares
(scipy.optimize.nnls) of the relative residuals (m - f)/(eps + f) on a subsample of
NNLS_ROWS rows; the grid point with the lowest log-space cost on all the data starts one
least_squares run.

RESULT.txt gets "key value" lines: the parameters, the status, nfev, njev, and the times
(import, read, start, fit, total since the interpreter ran this file's first line).
"""

import time

T_SCRIPT = time.perf_counter()

import sys  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import least_squares, nnls  # noqa: E402
from scipy.special import erf  # noqa: E402

T_IMPORTED = time.perf_counter()

SETTINGS = {
    "method": "trf",
    "jac": "2-point",
    "x_scale": "jac",
    "loss": "linear",
    "ftol": 1e-10,
    "xtol": 1e-10,
    "gtol": 1e-10,
    "max_nfev": 1000,
}
EPSILON = 1e-3  # 1/sr, the log loss's eps, as gonio's FitOptions::epsilon
GRID_POINTS = 12
NNLS_ROWS = 4000
WIDTH_DOMAIN = {"ggx": (5e-4, 10.0), "beckmann": (5e-4, 10.0), "blinn_phong": (1e-3, 1e6)}
WIDTH_DEFAULT = {"ggx": 0.1, "beckmann": 0.1, "blinn_phong": 100.0}
FRESNEL_DOMAIN = {"schlick": (0.0, 1.0), "dielectric": (1.0, 5.0)}
FRESNEL_GRID = {"schlick": (0.02, 0.1, 0.5), "dielectric": (1.3, 1.6, 2.5), "": (None,)}


def read_data(path):
    with open(path, "rb") as f:
        head = f.read(24)
        if head[:8] != b"GONIOFB1":
            raise SystemExit(f"{path}: not a gonio-bench-fit data file")
        n_fit, n_held = np.frombuffer(head[8:], dtype="<u8")
        rows = np.fromfile(f, dtype="<f8", count=int(n_fit + n_held) * 7)
    rows = rows.reshape(-1, 7)
    return rows[: int(n_fit)], rows[int(n_fit):]


def geometry(rows):
    """Cosines and tangents the formulas need, once per data set."""
    wi, wo = rows[:, 0:3], rows[:, 3:6]
    h = wi + wo
    h /= np.linalg.norm(h, axis=1)[:, None]
    g = {"cos_i": wi[:, 2], "cos_o": wo[:, 2], "cos_h": h[:, 2], "cos_d": np.sum(wi * h, axis=1)}
    for key, c in (("tan2_i", g["cos_i"]), ("tan2_o", g["cos_o"]), ("tan2_h", g["cos_h"])):
        g[key] = (1.0 - c * c) / (c * c)
    return g


def ggx_lobe(alpha, g):
    a2 = alpha * alpha
    d = a2 / (np.pi * g["cos_h"] ** 4 * (a2 + g["tan2_h"]) ** 2)
    g1_i = 2.0 / (1.0 + np.sqrt(1.0 + a2 * g["tan2_i"]))
    g1_o = 2.0 / (1.0 + np.sqrt(1.0 + a2 * g["tan2_o"]))
    return d * g1_i * g1_o / (4.0 * g["cos_i"] * g["cos_o"])


def beckmann_g1(alpha, tan2):
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        b = 1.0 / (alpha * np.sqrt(tan2))
        lam = (erf(b) - 1.0) / 2.0 + np.exp(-b * b) / (2.0 * b * np.sqrt(np.pi))
    # b > 6: Lambda < 1e-17 (and tan = 0 gives b = inf): G1 = 1.
    return np.where(b > 6.0, 1.0, 1.0 / (1.0 + lam))


def beckmann_lobe(alpha, g):
    a2 = alpha * alpha
    d = np.exp(-g["tan2_h"] / a2) / (np.pi * a2 * g["cos_h"] ** 4)
    return d * beckmann_g1(alpha, g["tan2_i"]) * beckmann_g1(alpha, g["tan2_o"]) / (
        4.0 * g["cos_i"] * g["cos_o"])


def blinn_phong_lobe(n, g):
    return (n + 8.0) / (8.0 * np.pi) * g["cos_h"] ** n


LOBES = {"ggx": ggx_lobe, "beckmann": beckmann_lobe, "blinn_phong": blinn_phong_lobe}


def schlick(f0, c):
    return f0 + (1.0 - f0) * (1.0 - c) ** 5


def dielectric(eta, c):
    g = np.sqrt(eta * eta - 1.0 + c * c)
    a = (g - c) / (g + c)
    b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
    return 0.5 * a * a * (1.0 + b * b)


FRESNEL = {"schlick": schlick, "dielectric": dielectric}


def lobe_values(lobe, width, fresnel, g):
    """The lobe with k_s = 1; lobe is (name, Fresnel kind or "")."""
    name, kind = lobe
    values = LOBES[name](width, g)
    return values * FRESNEL[kind](fresnel, g["cos_d"]) if kind else values


def model_values(lobe, p, g):
    return p[0] / np.pi + p[1] * lobe_values(lobe, p[2], p[3] if lobe[1] else None, g)


def automatic_start(lobe, g, f):
    lo, hi = WIDTH_DOMAIN[lobe[0]]
    widths = WIDTH_DEFAULT[lobe[0]] * 10.0 ** np.linspace(-2.5, 2.5, GRID_POINTS)
    widths = np.clip(widths, lo * 1.0001, hi * 0.9999)
    stride = max(1, len(f) // NNLS_ROWS)
    gs = {k: v[::stride] for k, v in g.items()}
    fs = f[::stride]
    w = 1.0 / (EPSILON + fs)
    best, best_cost = None, np.inf
    for width in widths:
        for fresnel in FRESNEL_GRID[lobe[1]]:
            lobe_col = lobe_values(lobe, width, fresnel, gs)
            a = np.column_stack([np.full_like(fs, 1.0 / np.pi), lobe_col]) * w[:, None]
            (rho, ks), _ = nnls(a, fs * w)
            p = (max(rho, 1e-6), max(ks, 1e-6), width) + ((fresnel,) if lobe[1] else ())
            r = np.log(EPSILON + model_values(lobe, p, g)) - np.log(EPSILON + f)
            cost = 0.5 * float(r @ r)
            if np.isfinite(cost) and cost < best_cost:
                best, best_cost = p, cost
    return best, best_cost


def fit(lobe, rows):
    g = geometry(rows)
    f = rows[:, 6]
    log_f = np.log(EPSILON + f)
    t0 = time.perf_counter()
    start, start_cost = automatic_start(lobe, g, f)
    t1 = time.perf_counter()
    lo, hi = WIDTH_DOMAIN[lobe[0]]

    def params(x):
        return (x[0], x[1], np.exp(x[2])) + tuple(x[3:])

    def residuals(x):
        return np.log(EPSILON + model_values(lobe, params(x), g)) - log_f

    x0 = np.array([start[0], start[1], np.log(start[2])] + list(start[3:]))
    lower, upper = [0.0, 0.0, np.log(lo)], [np.inf, np.inf, np.log(hi)]
    if lobe[1]:
        lower.append(FRESNEL_DOMAIN[lobe[1]][0])
        upper.append(FRESNEL_DOMAIN[lobe[1]][1])
        x0[3] = np.clip(x0[3], lower[3], upper[3])
    res = least_squares(residuals, x0, bounds=(lower, upper), **SETTINGS)
    t2 = time.perf_counter()
    p = tuple(float(v) for v in params(res.x))
    return {
        "params": p,
        "start": start,
        "start_cost": start_cost,
        "cost": float(res.cost),
        "status": int(res.status),
        "success": bool(res.success),
        "nfev": int(res.nfev),
        "njev": int(res.njev) if res.njev is not None else 0,
        "t_start": t1 - t0,
        "t_fit": t2 - t1,
    }


def lobe_of(model):
    """(distribution, Fresnel kind or "") of a model lambert+LOBE."""
    parts = model.split("+")
    name = parts[1] if len(parts) == 2 and parts[0] == "lambert" else ""
    base, _, kind = name.partition("_")
    if name in LOBES:
        return name, ""
    if base in ("ggx", "beckmann") and kind in FRESNEL:
        return base, kind
    raise SystemExit(f"model '{model}': only lambert+{{{', '.join(LOBES)}}}, with _schlick or "
                     "_dielectric for ggx and beckmann")


def main(argv):
    if len(argv) == 6 and argv[1] == "--eval":
        # The model at given parameters on the held-out rows, for gonio-bench-fit to check
        # the two formulas agree.
        _, held = read_data(argv[2])
        p = tuple(float(v) for v in argv[4].split(","))
        model_values(lobe_of(argv[3]), p, geometry(held)).astype("<f8").tofile(argv[5])
        return 0
    if len(argv) != 4:
        raise SystemExit(__doc__)
    lobe = lobe_of(argv[2])
    t_read = time.perf_counter()
    rows, _ = read_data(argv[1])
    t_read = time.perf_counter() - t_read
    r = fit(lobe, rows)
    t_end = time.perf_counter()
    with open(argv[3], "w") as out:
        out.write("params " + " ".join(repr(float(v)) for v in r["params"]) + "\n")
        out.write("start " + " ".join(repr(float(v)) for v in r["start"]) + "\n")
        for key in ("start_cost", "cost", "status", "success", "nfev", "njev", "t_start",
                    "t_fit"):
            out.write(f"{key} {r[key]}\n")
        out.write(f"t_import {T_IMPORTED - T_SCRIPT}\n")
        out.write(f"t_read {t_read}\n")
        out.write(f"t_script {t_end - T_SCRIPT}\n")
        out.write(f"n {len(rows)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
