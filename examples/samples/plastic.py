#!/usr/bin/env python3
"""A sample file (docs/reference.md §5.1) of a glossy plastic, from formulas written here.

Lambert (rho) plus a GGX microfacet lobe (Walter et al. 2007, eq. 33 for D, eq. 34 for
Smith's G1, separable G) with Schlick's Fresnel (Schlick 1994), F0 = 0.04: a dielectric
coat of index 1.5. Half of the directions over the hemisphere, half around the mirror
direction; multiplicative Gaussian noise with its sigma; optionally a share of gross
outliers (3 to 10 times too high). Written independently of gonio's models, so that a fit
of it is a test against a truth the fitter did not produce.

    python3 examples/samples/plastic.py -n 20000 > plastic.csv
    gonio-fit plastic.csv --model auto -o fit.json
"""
import argparse
import sys

import numpy as np


def ggx_d(cos_h, a):
    tan2 = (1 - cos_h**2) / cos_h**2
    return 1 / (np.pi * a * a * cos_h**4 * (1 + tan2 / (a * a)) ** 2)


def ggx_g1(c, a):
    tan2 = (1 - c * c) / (c * c)
    return 2 / (1 + np.sqrt(1 + a * a * tan2))


def directions(rng, n, max_theta):
    t = max_theta * np.sqrt(rng.random(n))
    p = 2 * np.pi * rng.random(n)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", type=int, default=20000, help="samples drawn (a few fall below the horizon)")
    ap.add_argument("--rho", type=float, default=0.5)
    ap.add_argument("--alpha", type=float, default=0.1)
    ap.add_argument("--f0", type=float, default=0.04)
    ap.add_argument("--noise", type=float, default=0.02, help="relative sigma")
    ap.add_argument("--outliers", type=float, default=0.0, help="share of gross outliers")
    ap.add_argument("--max-theta", type=float, default=80.0, help="degrees")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    tmax = np.radians(a.max_theta)
    wi = directions(rng, a.n, tmax)
    wo = directions(rng, a.n, tmax)
    mirror = np.stack([-wi[:, 0], -wi[:, 1], wi[:, 2]], 1) + 0.15 * rng.standard_normal((a.n, 3))
    mirror /= np.linalg.norm(mirror, axis=1)[:, None]
    peak = rng.random(a.n) < 0.5
    wo[peak] = mirror[peak]
    keep = wo[:, 2] > np.cos(tmax)
    wi, wo = wi[keep], wo[keep]
    h = wi + wo
    h /= np.linalg.norm(h, axis=1)[:, None]
    ci, co, cd = wi[:, 2], wo[:, 2], np.sum(wi * h, 1)
    fresnel = a.f0 + (1 - a.f0) * (1 - cd) ** 5
    f = a.rho / np.pi + fresnel * ggx_d(h[:, 2], a.alpha) * ggx_g1(ci, a.alpha) * ggx_g1(co, a.alpha) / (4 * ci * co)
    y = f * (1 + a.noise * rng.standard_normal(len(f)))
    gross = rng.random(len(f)) < a.outliers
    y[gross] *= rng.uniform(3, 10, gross.sum())
    deg = np.degrees
    rows = np.stack([deg(np.arccos(wi[:, 2])), deg(np.arctan2(wi[:, 1], wi[:, 0])),
                     deg(np.arccos(wo[:, 2])), deg(np.arctan2(wo[:, 1], wo[:, 0])), y, a.noise * f], 1)
    print("# gonio samples format_version=1")
    print("theta_i,phi_i,theta_o,phi_o,brdf,sigma")
    np.savetxt(sys.stdout, rows, delimiter=",", fmt="%.17g")


if __name__ == "__main__":
    main()
