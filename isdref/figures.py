"""The paper's Figures 4-7 regenerated, the controller comparison, and the verdicts of
claims C4-C7 drawn from them.

Each ``*_data`` function computes; each ``plot_*`` function draws on a matplotlib
figure; the verdict functions turn the data into a claim verdict with numbers.
"""
from __future__ import annotations

import matplotlib
import numpy as np
from cycler import cycler
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import AutoMinorLocator, MaxNLocator
from scipy.signal import csd, welch

from . import engine, linear, montecarlo, paper, quartercar
from .claims import Claim
from .controllers import LAWS
from .road import Road

OUT_LABELS = ("body acceleration (m/s²)", "working space (m)", "dynamic tire load (N)")
PSD_UNITS = ("(m/s²)²/Hz", "m²/Hz", "N²/Hz")

# The one palette of every plot (Okabe-Ito, safe for colour-blind readers): a system has
# the same colour in every figure; OTHERS colours every other system (e.g. the standard
# layouts) and never repeats S0's or S4's.
COLORS = {"S0": "#000000",              # passive S0
          "S4": "#D55E00",              # S4 with PDD
          "S4 linear": "#0072B2",       # S4 with the fixed damper c = 1000 N s/m
          "better": "#009E73",          # shading: a band where the paper says S4 is better
          "worse": "#E69F00"}           # ... worse
OTHERS = ("#009E73", "#CC79A7", "#56B4E9", "#E69F00", "#8C564B", "#7F7F7F")
CMAP = "viridis"                        # maps of a quantity over two parameters (Fig. 4)

# Figure 6 as the paper describes it (Section 4.3); its other figures are claims C4-C6
FIG6_PAPER = {"text": "S4's body acceleration is clearly lower than S0's throughout, its "
                      "working space somewhat lower, and its dynamic tire load higher (but "
                      "within a reasonable range)",
              "source": "Section 4.3, Figure 6"}


def style():
    """The plotting style of every isdref figure, as a matplotlib rc context.

    Sets the colour cycle to :data:`OTHERS` (so a plot that does not name its colours
    never borrows S0's or S4's), readable font sizes, and a fixed SVG hash salt so
    that SVG files are reproducible.

    Examples
    --------
    >>> with style():
    ...     pass
    """
    return matplotlib.rc_context({"axes.prop_cycle": cycler(color=OTHERS),
                                  "font.size": 10, "axes.titlesize": 10,
                                  "axes.labelsize": 10, "legend.fontsize": 9,
                                  "svg.hashsalt": "isdref"})


# --- Figure 4: J1-J3 of S4 over (cmax, cmin) ------------------------------------------------

def fig4_data(n_cmax=21, n_cmin=11, seeds=4, duration=100.0, dt=1e-3, road=None):
    """Pooled J1-J3 of S4 (Table 2 parameters, PDD) on a cmax x cmin grid.

    Grid points with cmin > cmax are left NaN (no such damper exists).

    Returns
    -------
    dict
        ``cmax`` (n_cmax,), ``cmin`` (n_cmin,), ``J`` (3, n_cmin, n_cmax), ``star``
        (Table 2's cmax, cmin), ``s0`` (S0's pooled J1-J3 on the same roads) and
        ``limits`` (eq. 23's bounds per reading, :func:`isdref.paper.eq23_limits`).
    """
    ranges = paper.fig4_ranges()
    cmax = np.linspace(*ranges["cmax"], n_cmax)
    cmin = np.linspace(*ranges["cmin"], n_cmin)
    pts = [(i, j) for i in range(n_cmin) for j in range(n_cmax) if cmin[i] <= cmax[j]]
    sets = [{"cmin": float(cmin[i]), "cmax": float(cmax[j])} for i, j in pts]
    res = engine.simulate("S4", sets, "pdd", range(seeds), duration, dt, road)
    pooled = np.sqrt((res.J ** 2).mean(axis=1))                     # (P, 3)
    J = np.full((3, n_cmin, n_cmax), np.nan)
    for (i, j), v in zip(pts, pooled):
        J[:, i, j] = v
    s0 = engine.simulate("S0", None, "passive", range(seeds), duration, dt, road)
    s0 = np.sqrt((s0.J[0] ** 2).mean(axis=0))                       # the same roads
    p = paper.default_params("S4")
    return {"cmax": cmax, "cmin": cmin, "J": J, "star": (p["cmax"], p["cmin"]),
            "seeds": seeds, "duration": duration, "s0": s0,
            "limits": {r: {k: float(v) for k, v in paper.eq23_limits(r, s0).items()}
                       for r in paper.READINGS}}


def fig4_feasible(d, reading):
    """Where S4 + PDD meets eq. 23 on the Fig. 4 grid (J1, J2 and J3 within their bounds
    under `reading`, :func:`isdref.paper.eq23_limits`); False where cmin > cmax.

    Returns
    -------
    ndarray of bool, (n_cmin, n_cmax)
    """
    lim = d["limits"][reading]
    J1, J2, J3 = d["J"]
    with np.errstate(invalid="ignore"):
        return (J1 <= lim["J1"]) & (J2 <= lim["J2"]) & (J3 <= lim["J3"])


FIG4_PANELS = (("J1: RMS body acceleration", "J1 (m/s²)"), ("J2: RMS working space", "J2 (m)"),
               ("J3: RMS dynamic tire load", "J3 (N)"))


def plot_fig4(fig, d):
    """Contours of J1, J2, J3 over (cmax, cmin), Table 2's optimum starred; eq. 23's
    bound of each panel's J dashed and the region outside eq. 23 hatched (relative
    reading; the legend says how much of the map the absolute reading leaves)."""
    axs = fig.subplots(1, 3)
    rel = d["limits"]["relative"]
    exists = np.isfinite(d["J"][0])
    outside = np.where(exists, ~fig4_feasible(d, "relative"), np.nan).astype(float)
    for ax, Z, key, (title, label) in zip(axs, d["J"], ("J1", "J2", "J3"), FIG4_PANELS):
        # colour range up to the 90th percentile: near cmax = 0 the car is undamped
        # and its RMS dwarfs the rest of the map
        levels = np.linspace(np.nanmin(Z), np.nanpercentile(Z, 90), 15)
        cs = ax.contourf(d["cmax"], d["cmin"], Z, levels=levels, cmap=CMAP, extend="max")
        cs.set_edgecolor("face")                      # no seams between bands in SVG
        ax.contour(d["cmax"], d["cmin"], Z, levels=levels, colors="k", linewidths=0.3)
        bar = fig.colorbar(cs, ax=ax, shrink=0.85, format="%.4g")
        bar.set_label(label)
        if np.nanmax(outside) > 0.5:
            ax.contourf(d["cmax"], d["cmin"], outside, levels=[0.5, 1.5], colors="none",
                        hatches=["////"])
        if np.nanmin(Z) < rel[key] < np.nanmax(Z):
            ax.contour(d["cmax"], d["cmin"], Z, levels=[rel[key]], colors="k",
                       linewidths=1.6, linestyles="--")
        ax.plot(*d["star"], ls="none", marker="*", ms=14, color=COLORS["S4"], mec="w",
                clip_on=False)                        # Table 2's design, on the map's edge
        ax.xaxis.set_major_locator(MaxNLocator(2, steps=[1, 2, 5, 10]))
        ax.xaxis.set_minor_locator(AutoMinorLocator(2))
        ax.set_xlabel("cmax (N s/m)")
        ax.set_ylabel("cmin (N s/m)")
        ax.set_title(title)
    n_abs, n = int(fig4_feasible(d, "absolute").sum()), int(exists.sum())
    fig.legend(handles=[
        Patch(facecolor="none", edgecolor="k", hatch="////",
              label="outside eq. 23 (relative reading)"),
        Line2D([], [], color="k", lw=1.6, ls="--",
               label="the panel's eq. 23 bound"),
        Line2D([], [], ls="none", label=f"absolute reading: {n_abs} of {n} points feasible")],
        loc="outside lower center", ncols=3, frameon=False)


def _trend(values):
    """Fraction of consecutive differences that are negative (1 = monotone falling)."""
    v = values[np.isfinite(values)]
    dv = np.diff(v)
    return float(np.mean(dv < 0)) if dv.size else np.nan


def verdict_c5(d):
    """Claim C5 against the Fig. 4 grid."""
    J1, J2, J3 = d["J"]
    cmin, cmax = d["cmin"], d["cmax"]
    top = J1[:, -1]                                         # cmax at its upper limit
    i_min = int(np.nanargmin(top))
    gi, gj = np.unravel_index(np.nanargmin(J1), J1.shape)
    star_row = int(np.argmin(np.abs(cmin - d["star"][1])))
    checks = {
        "J1 minimal at low cmin with cmax at the upper limit":
            bool(cmin[i_min] <= 500 and gj >= len(cmax) - 2),
        "J1 falls as cmax grows": _trend(J1[star_row]) >= 0.8,
        "J2 falls as cmin grows": _trend(J2[:, -1]) >= 0.8,
        "J2 falls as cmax grows": _trend(J2[star_row]) >= 0.8,
        "J3 falls as cmin grows": _trend(J3[:, -1]) >= 0.8,
        "J3 falls as cmax grows (quickly, then flat)": _trend(J3[star_row]) >= 0.6,
    }
    n_ok = sum(checks.values())
    failed = [k for k, v in checks.items() if not v]
    return Claim(
        "C5", checks,
        {"J1 argmin cmin at cmax max (N s/m)": float(cmin[i_min]),
         "J1 global argmin cmax (N s/m)": float(cmax[gj]),
         "J1 global argmin cmin (N s/m)": float(cmin[gi])},
        {"J1 argmin cmin at cmax max (N s/m)": paper.claims()["C5"]["cmin_at_J1_min"]},
        f"{n_ok} of {len(checks)} trends hold on the {len(cmax)} x {len(cmin)} grid of cmax x "
        "cmin" + (": every one" if not failed else "; not: " + "; ".join(failed)),
        summary=f"{n_ok} of {len(checks)} Fig. 4 trends hold; J1 is lowest at cmin = "
                f"{cmin[i_min]:g} N s/m with cmax at its limit (paper: about "
                f"{paper.claims()['C5']['cmin_at_J1_min']:g})"
                + ("" if not failed else "; not: " + "; ".join(failed)),
        where="Figure 4").to_dict()


# --- Figures 5-7: gains, time histories, spectra ------------------------------------------

def spectra_data(seeds=2, duration=200.0, dt=1e-3, road=None, nperseg=8192):
    """Simulated S0 (passive) and S4 (PDD) on the same roads: histories, Welch PSDs
    and the H1 estimate of the body-acceleration gain abs(Z_s''/Z_r').

    Returns
    -------
    dict
        ``f`` (Hz), ``psd`` {S0, S4}: (3, nf), ``gain_sim`` {S0, S4}: (nf,),
        ``coherence`` {S0, S4}, ``t``, ``hist`` {S0, S4}: (4, n) of seed 0,
        ``gain_lin`` {S0, S4 (c = 1000)} and ``f_lin``, ``averages`` (Welch segments over
        all seeds: the n_d of the estimates' random errors).
    """
    road = road or Road()
    n = int(round(duration / dt))
    roads = [road.sample(n, dt, np.random.default_rng(s)) for s in range(seeds)]
    out = {"psd": {}, "gain_sim": {}, "coherence": {}, "hist": {}}
    for name, law in (("S0", "passive"), ("S4", "pdd")):
        res = engine.simulate(name, None, law, range(seeds), duration, dt, road, record_every=1)
        P, G, C = [], [], []
        for s in range(seeds):
            y = res.history[0, s]
            vr = np.diff(roads[s]) / dt                       # road velocity per step
            f, p = welch(y[:3], fs=1 / dt, nperseg=nperseg, axis=-1)
            _, pxx = welch(vr, fs=1 / dt, nperseg=nperseg)
            _, pxy = csd(vr, y[0], fs=1 / dt, nperseg=nperseg)
            P.append(p)
            G.append(pxy / pxx)
            C.append(np.abs(pxy) ** 2 / (pxx * p[0]))
        out["f"] = f
        out["psd"][name] = np.mean(P, axis=0)
        out["gain_sim"][name] = np.abs(np.mean(G, axis=0))
        out["coherence"][name] = np.mean(C, axis=0)
        out["hist"][name] = res.history[0, 0]
    out["t"] = np.arange(n) * dt
    out["averages"] = seeds * (1 + (n - 1 - nperseg) // (nperseg // 2))   # Welch segments
    f_lin = np.logspace(np.log10(0.05), np.log10(20.0), 800)
    out["f_lin"] = f_lin
    out["gain_lin"] = {name: linear.body_acceleration_gain(quartercar.build(name), 1000.0, f_lin)
                       for name in ("S0", "S4")}
    out["seeds"], out["duration"] = seeds, duration
    return out


def gain_ratio(d, z=1.96):
    """S4 (PDD) over S0's simulated gain, with its 95 % interval.

    The H1 estimate of abs(H) from n_d averages has the normalized random error
    sqrt(1 - g2) / (sqrt(g2) sqrt(2 n_d)), g2 the coherence (Bendat & Piersol, Random Data,
    4th ed. 2010, Table 9.6); the two systems run on independent estimates of the same
    roads' spectra, so the ratio's log has the errors of both in quadrature (a conservative
    interval: common random roads only lower it).

    Returns
    -------
    ratio, low, high : ndarray
        On ``d['f']``.
    """
    eps = [np.sqrt(np.clip(1.0 - d["coherence"][n], 0.0, None)
                   / (np.clip(d["coherence"][n], 1e-12, None) * 2 * d["averages"]))
           for n in ("S0", "S4")]
    ratio = d["gain_sim"]["S4"] / d["gain_sim"]["S0"]
    half = z * np.hypot(*eps)
    return ratio, ratio * np.exp(-half), ratio * np.exp(half)


def plot_fig5(fig, d):
    """Body-acceleration gains of S0 and S4 on a log frequency axis (exact linear, and
    PDD's H1 estimate), the ratio S4/S0 with its 95 % interval, and the coherence that
    says where PDD's gain is a linear description at all."""
    f = d["f"]
    band = (f >= 0.1) & (f <= 20)
    gain, ratio_ax, coh = fig.subplots(3, 1, sharex=True, height_ratios=(3, 2, 1.4))
    gain.loglog(d["f_lin"], d["gain_lin"]["S0"], color=COLORS["S0"],
                label="S0 passive (linear, exact)")
    gain.loglog(d["f_lin"], d["gain_lin"]["S4"], "--", color=COLORS["S4 linear"],
                label="S4, fixed c = 1000 N s/m (linear, exact)")
    gain.loglog(f[band], d["gain_sim"]["S0"][band], ":", lw=1.2, color=COLORS["S0"],
                label="S0 from simulation (H1)")
    gain.loglog(f[band], d["gain_sim"]["S4"][band], color=COLORS["S4"],
                label="S4 with PDD, equivalent gain (H1)")
    gain.set_ylabel("gain |Zs''/Zr'| (1/s)")
    gain.legend(fontsize=8, loc="lower left")
    ratio, lo, hi = gain_ratio(d)
    ratio_ax.fill_between(f[band], lo[band], hi[band], color=COLORS["S4"], alpha=0.25, lw=0,
                          label="95 % interval")
    ratio_ax.semilogx(f[band], ratio[band], color=COLORS["S4"], label="S4 with PDD / S0 (H1)")
    lin = d["gain_lin"]["S4"] / d["gain_lin"]["S0"]
    ratio_ax.semilogx(d["f_lin"], lin, "--", color=COLORS["S4 linear"],
                      label="S4 fixed c / S0 (linear, exact)")
    ratio_ax.axhline(1.0, color="0.4", lw=0.8)
    ratio_ax.set_ylabel("ratio to S0 (-)")
    ratio_ax.legend(fontsize=8, loc="upper left")
    for name, style_ in (("S0", ":"), ("S4", "-")):
        coh.semilogx(f[band], d["coherence"][name][band], style_, color=COLORS[name],
                     label=f"{name} {'passive' if name == 'S0' else 'with PDD'}")
    coh.set_ylim(0, 1.05)
    coh.set_ylabel("coherence (-)")
    coh.set_xlabel("frequency (Hz)")
    coh.legend(fontsize=8, loc="lower left", ncols=2)
    for ax in (gain, ratio_ax, coh):
        ax.axvspan(0.1, 15, color="0.94", zorder=0)
        ax.set_xlim(0.1, 20)


def verdict_c4(d):
    """Claim C4: is S4's (PDD) gain below S0's over 0.2-15 Hz?"""
    f = d["f"]
    band = (f >= 0.2) & (f <= 15)
    below = d["gain_sim"]["S4"][band] < d["gain_sim"]["S0"][band]
    frac = float(below.mean())
    lo = f[band][~below]
    key = "fraction of 0.2-15 Hz where S4 (PDD) < S0"
    where_not = "" if frac == 1.0 else f", not at {_spans_text(lo, f[1] - f[0])}"
    checks = {"S4 below S0 over all of 0.2-15 Hz": frac == 1.0,
              "S4 below S0 over most (at least half) of 0.2-15 Hz": frac >= 0.5}
    return Claim(
        "C4", checks,
        {key: frac, "frequencies where it is not (Hz)": [float(x) for x in lo[:12]]},
        {key: 1.0},
        f"equivalent gain of S4 with PDD (cross-spectral H1 estimate from {d['seeds']} x "
        f"{d['duration']:g} s) lies below S0's over {100 * frac:.0f} % of 0.2-15 Hz{where_not}",
        summary=f"S4's equivalent gain is below S0's over {100 * frac:.0f} % of 0.2-15 Hz"
                + where_not,
        where="Figure 5").to_dict()


def _spans_text(freqs, step):
    """Sorted frequencies on a grid of `step` as runs: '0.244-0.977 Hz and 10.4 Hz'."""
    runs = []
    for x in freqs:
        if runs and x - runs[-1][-1] <= 1.5 * step:
            runs[-1].append(x)
        else:
            runs.append([x])
    parts = [f"{r[0]:.3g} Hz" if len(r) == 1 else f"{r[0]:.3g}-{r[-1]:.3g} Hz" for r in runs]
    return " and ".join([", ".join(parts[:-1]), parts[-1]] if len(parts) > 1 else parts)


FIG6_WINDOW = (20.0, 30.0)         # s: the stretch of seed 0's run that Fig. 6 shows


def plot_fig6(fig, d, window=FIG6_WINDOW):
    """Time histories of the three outputs of S0 and S4 over `window` (s)."""
    axs = fig.subplots(3, 1, sharex=True)
    t = d["t"]
    sel = (t >= window[0]) & (t < window[1])
    for i, ax in enumerate(axs):
        ax.plot(t[sel], d["hist"]["S0"][i, sel], color=COLORS["S0"], lw=0.8, label="S0 passive")
        ax.plot(t[sel], d["hist"]["S4"][i, sel], color=COLORS["S4"], lw=0.8, label="S4 with PDD")
        ax.set_ylabel(OUT_LABELS[i].replace(" (", "\n("))
    axs[0].legend(loc="upper right", ncols=2)
    axs[-1].set_xlabel("time (s)")


def window_rms(d, window=FIG6_WINDOW):
    """RMS of the three outputs of S0 and S4 over the window Fig. 6 shows.

    Returns
    -------
    dict
        ``window_s`` and ``{S0, S4}``: ``{quantity: RMS}`` in m/s^2, m and N.
    """
    t = d["t"]
    sel = (t >= window[0]) & (t < window[1])
    names = ("body acceleration", "working space", "dynamic tire load")
    out = {"window_s": list(window)}
    for sys in ("S0", "S4"):
        h = d["hist"][sys][:3, sel]
        out[sys] = dict(zip(names, np.sqrt(np.mean(h ** 2, axis=1)).tolist()))
    return out


def summary_fig6(rms):
    """What Fig. 6 shows, in one sentence, from :func:`window_rms`."""
    units = dict(zip(rms["S0"], ("m/s^2", "m", "N")))
    parts = [f"{q} {rms['S4'][q]:.4g} vs {rms['S0'][q]:.4g} {units[q]} "
             f"({100 * (rms['S4'][q] / rms['S0'][q] - 1):+.0f} %)" for q in rms["S0"]]
    return (f"over {rms['window_s'][0]:g}-{rms['window_s'][1]:g} s of seed 0, RMS of S4 (PDD) "
            "vs S0: " + "; ".join(parts))


C6_BANDS = {"acc 0-15 Hz": (0, 0.0, 15.0, "better"), "acc 0-5 Hz": (0, 0.0, 5.0, "better"),
            "acc 5-15 Hz": (0, 5.0, 15.0, "better"), "travel 0-1 Hz": (1, 0.0, 1.0, "worse"),
            "travel 1-2 Hz": (1, 1.0, 2.0, "better"), "tire 2-4 Hz": (2, 2.0, 4.0, "better")}


def band_ratios(d):
    """Power of S4 / power of S0 in each band the paper names (Fig. 7)."""
    f = d["f"]
    out = {}
    for label, (i, lo, hi, _) in C6_BANDS.items():
        m = (f > lo) & (f <= hi)
        out[label] = float(np.trapezoid(d["psd"]["S4"][i, m], f[m])
                           / np.trapezoid(d["psd"]["S0"][i, m], f[m]))
    return out


# the bands of C6_BANDS that Fig. 7 shades (5-15 Hz is the complement of 0-5 Hz within
# 0-15 Hz; the darker 0-5 Hz shows "most improvement below 5 Hz")
FIG7_SHADED = ("acc 0-15 Hz", "acc 0-5 Hz", "travel 0-1 Hz", "travel 1-2 Hz", "tire 2-4 Hz")


def plot_fig7(fig, d):
    """Welch PSDs of the three outputs of S0 and S4, the paper's bands shaded."""
    axs = fig.subplots(3, 1, sharex=True)
    f = d["f"]
    m = (f > 0) & (f <= 20)
    for i, ax in enumerate(axs):
        ax.semilogy(f[m], d["psd"]["S0"][i, m], color=COLORS["S0"], lw=0.9, label="S0 passive")
        ax.semilogy(f[m], d["psd"]["S4"][i, m], color=COLORS["S4"], lw=0.9, label="S4 with PDD")
        for label in FIG7_SHADED:
            k, lo, hi, want = C6_BANDS[label]
            if k == i:
                ax.axvspan(lo, hi, color=COLORS[want], alpha=0.14, lw=0, zorder=0)
        ax.set_ylabel(f"PSD of {OUT_LABELS[i].split(' (')[0]}\n({PSD_UNITS[i]})")
    handles = axs[0].get_legend_handles_labels()[0] + [
        Patch(color=COLORS[w], alpha=0.3, lw=0, label=f"the paper: S4 {w}")
        for w in ("better", "worse")]
    axs[0].legend(handles=handles, loc="upper right", ncols=2)
    axs[-1].set_xlabel("frequency (Hz)")


def verdict_c6(d):
    """Claim C6: the band statements of Fig. 7 as S4/S0 band-power ratios."""
    r = band_ratios(d)
    checks = {label: (r[label] < 1) == (want == "better")
              for label, (_, _, _, want) in C6_BANDS.items()}
    most = "acc: most improvement below 5 Hz"
    checks[most] = r["acc 0-5 Hz"] < r["acc 5-15 Hz"]
    n_ok = sum(checks.values())
    failed = [k for k, v in checks.items() if not v]
    return Claim(
        "C6", checks, {"S4/S0 band power": r},
        {label: want for label, (_, _, _, want) in C6_BANDS.items()} | {most: "yes"},
        f"{n_ok} of {len(checks)} band statements hold (S4/S0 band power: "
        + "; ".join(f"{k} {r[k]:.2f}" for k in r) + ")",
        summary=f"{n_ok} of {len(checks)} band statements hold; S4/S0 body-acceleration power "
                f"{r['acc 0-15 Hz']:.2f} over 0-15 Hz, {r['acc 0-5 Hz']:.2f} below 5 Hz"
                + ("" if not failed else "; not: " + "; ".join(failed)),
        row_label="band", where="Figure 7").to_dict()


# --- controller comparison (claim C7) -------------------------------------------------------

def controllers_data(seeds=8, duration=50.0, dt=1e-3, road=None):
    """S4 (Table 2 parameters, its cmin/cmax) under every law, and S0 passive.

    Returns
    -------
    list of dict
        One row per law: J1-J3 (means over the seeds), J1's change against S0 on the
        same roads with its paired 95 % interval (%: ``J1_vs_S0_pct``,
        ``J1_vs_S0_ci95_low``, ``J1_vs_S0_ci95_high``) and the damper statistics
        (jitter: switches per second, RMS body jerk).
    """
    rows = []
    base = engine.simulate("S0", None, "passive", range(seeds), duration, dt, road)
    runs = [("S0", "passive", base)] + [
        ("S4", law, engine.simulate("S4", None, law, range(seeds), duration, dt, road))
        for law in LAWS]
    for structure, law, result in runs:
        r = engine.summarize(result)
        change, half = montecarlo.ci95(100 * (result.J[0][:, 0] / base.J[0][:, 0] - 1))
        rows.append({"structure": structure, "law": law,
                     **{k: r[k] for k in ("J1", "J2", "J3")}, "J1_vs_S0_pct": change,
                     "J1_vs_S0_ci95_low": change - half, "J1_vs_S0_ci95_high": change + half,
                     **r["controller_stats"]})
    return rows


def verdict_c7(rows):
    """Claim C7: PDD's jitter (RMS body jerk) against ADD, SH-ADD and passive S0."""
    by = {(r["structure"], r["law"]): r for r in rows}
    pdd, add, shadd = by[("S4", "pdd")], by[("S4", "add")], by[("S4", "sh-add")]
    s0 = by[("S0", "passive")]
    less_jitter = pdd["jerk_rms"] < add["jerk_rms"] and pdd["jerk_rms"] < shadd["jerk_rms"]
    vs_passive = pdd["jerk_rms"] / s0["jerk_rms"]
    checks = {"PDD's RMS body jerk below ADD's and SH-ADD's": less_jitter,
              "PDD's RMS body jerk within 1.5x the passive S0's": vs_passive < 1.5}
    return Claim(
        "C7", checks,
        {"RMS jerk (m/s^3)": {k: by[("S4", k)]["jerk_rms"] for k in LAWS}
         | {"S0 passive": s0["jerk_rms"]},
         "switches per s": {k: by[("S4", k)]["switches_per_s"] for k in LAWS}
         | {"S0 passive": s0["switches_per_s"]}},
        "qualitative",
        f"RMS body jerk: PDD {pdd['jerk_rms']:.0f}, ADD {add['jerk_rms']:.0f}, SH-ADD "
        f"{shadd['jerk_rms']:.0f}, passive S0 {s0['jerk_rms']:.0f} m/s^3 (PDD/S0 = "
        f"{vs_passive:.2f}); the ideal on-off dampers of ADD and SH-ADD chatter at the solver's "
        "rate, PDD modulates continuously between its saturations "
        f"({pdd['switches_per_s']:.0f} regime changes per second)",
        summary=f"PDD's RMS body jerk is {pdd['jerk_rms']:.0f} m/s^3 against ADD's "
                f"{add['jerk_rms']:.0f} and SH-ADD's {shadd['jerk_rms']:.0f} "
                f"({vs_passive:.2f} x the passive S0's {s0['jerk_rms']:.0f})",
        row_label="damping law", where="controller comparison table").to_dict()
