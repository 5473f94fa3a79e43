#!/usr/bin/env python3
"""Decode raw YDLIDAR X4 serial captures and measure the device's sampling process.

    scripts/x4-captures.py [--json] CAPTURE...

Each CAPTURE is the byte stream read from an X4 after the start-scan command, for
example the `scan1.data`, `scan2.data` and `scan3.data` files of
github.com/deepakkamesh/ydlidar, which begin with the scan-start reply header
`A5 5A 05 00 00 40 81`. That repository states no licence, so the captures are not
copied into this one (`git show HEAD:scan1.data` in a clone of it gives them). Bytes
before the first valid packet header, and garbage between packets, are skipped and
counted. The default output is markdown tables, one column per capture; `--json`
prints the same figures as JSON. Standard library only.

Protocol decoded
----------------
A scan packet is `10 + 2·LSN` bytes, all words little-endian:

    AA 55 | CT | LSN | FSA u16 | LSA u16 | CS u16 | LSN × sample u16

- PH (`0x55AA`) marks the packet. CT bit 0 set marks the ring-start packet, the first
  of a revolution. LSN is the number of samples.
- CS is the XOR of every 16-bit word of the packet except CS itself: PH, `CT | LSN<<8`,
  FSA, LSA and each sample. A header whose checksum does not match (or whose LSN is 0)
  is counted as a checksum failure and decoding resynchronises one byte later.
- A sample `S` is a range of `S/4` mm; 0 means no return.
- FSA and LSA are the raw (uncorrected) angles of the first and last sample:
  `(value >> 1) / 64` degrees; bit 0 is a check bit the X4 always sets.
- Sample `i` (0-based) lies at the uncorrected angle `FSA + diff/(LSN−1)·i`, with
  `diff = (LSA − FSA) mod 360`. The corrected angle adds the triangulation term
  `atan(21.8·(155.3 − d)/(155.3·d))` in degrees (0 for `d = 0`), which is 0 at
  155.3 mm and tends to −7.99° far away.
- A revolution runs from one ring-start packet up to the next. Packets before the
  first ring start, and the packets after the last one, belong to no revolution. A
  revolution is *complete* when no checksum failure or skipped byte falls inside it
  (nor just before its closing ring start); only complete revolutions are measured.

Figures
-------
- *packets*, *checksum failures* (and how many of them sat right where the previous
  packet ended, i.e. were real packets corrupted rather than false headers found while
  resynchronising), *bytes skipped*, *truncated tail* (the unfinished last packet).
- *samples per revolution*: the sum of LSN over a complete revolution's packets,
  its ring-start packet included; min, p5, median, p95, max. *Steady* revolutions are
  the complete ones whose samples lie within ±5 % of the median and whose two ring
  starts lie within 5° of the capture's usual ring-start angle (this drops the
  motor's spin-up at the start of a capture). Revolutions off the median by more than
  5 % are listed with the angle they sweep (the sum of every packet's diff and every
  packet-to-packet jump): about 720° means a missed ring start, about 360° a slow or
  fast revolution, less an early ring start.
- *revolution rate*: `5000 / samples` Hz per revolution (the X4 samples at 5 kHz).
  For comparison, *rate from spacing* is `5000 · spacing / 360`: the rate the along-
  packet spacing implies if samples covered the full circle without gaps.
- *zero fraction*: the share of samples that are 0 (no return), overall and its
  p5/median/p95 over revolutions.
- *LSN distribution*: the most common samples-per-packet values and their shares.
- *spacing*: the raw angular step along a packet, `diff/(LSN−1)` for LSN > 1,
  median, p5–p95 and standard deviation in degrees.
- *packet-to-packet jump*: `FSA(next) − LSA(this)` wrapped to (−180°, 180°], divided by
  this packet's spacing, over consecutive non-ring-start packets of LSN > 1 with
  nothing lost between them. A ratio near 1 means the sample line continues across the
  packet boundary; a larger one is an angular gap with no samples. *Continues* is the
  share with a ratio in 0.5–1.5; *gap per revolution* is the angle per revolution
  not covered: the sum over its transitions of `max(0, jump − spacing)`.
- *drift*: over adjacent steady revolutions, the standard deviation of the successive
  differences of samples per revolution, the standard deviation of the series itself,
  and the series' lag-1 autocorrelation (near 0: white jitter around a fixed speed;
  near 1: slow wander of the motor speed; negative: a controller correcting back).
- anomalies: revolutions over 1.5× the median samples (a missed ring start), under
  0.5× (a spurious or early ring start); packets whose raw angles go backwards
  (`(LSA − FSA) mod 360 > 180`, i.e. LSA behind FSA); sample pairs inside a packet,
  both non-zero, whose *corrected* angles go backwards (the range correction differs
  by more than one step), overall and inside steady revolutions; packets with LSN > 80
  or a check bit clear.
- ring start: the number of ring-start packets, their LSN values and FSA (median and
  range in degrees), and the jumps from the previous packet's LSA into the ring start
  and from the ring start to the next packet's FSA, in units of the spacing.
- zeros in runs: over the sample stream (packets in order, broken where bytes were
  lost), the share of zero samples in runs of two or more consecutive zeros against
  isolated ones, and the longest run.
- zeros against range: each zero sample's *neighbour distance* is the smaller of the
  nearest non-zero ranges before and after it in the stream. *Zero rate* per range
  bin is zeros with a neighbour in the bin over (those zeros + non-zero samples in
  the bin): an estimate of the dropout probability near that range. *At an edge* is
  the share of zero runs whose two neighbours differ by more than 10 % of the smaller,
  against the same share for consecutive non-zero pairs; the p99, p99.9 and largest
  relative step `|d1 − d0| / min(d0, d1)` between consecutive non-zero samples tell how
  large a range discontinuity the device reports without a zero between.
"""

import argparse
import json
import math
import pathlib
import struct
import sys
from collections import Counter

SAMPLE_RATE_HZ = 5000.0
PH = 0x55AA
HEADER_LEN = 10
MAX_LSN = 80  # the largest LSN the X4 protocol documents
RANGE_BINS_MM = [0, 500, 1000, 2000, 4000, 8000, math.inf]
EDGE_RATIO = 0.10  # relative range change that counts as a depth edge
STEADY_BAND = 0.05  # steady revolutions lie within ±5 % of the median samples
USUAL_RING_START_TOL_DEG = 5.0


# --- small statistics helpers -------------------------------------------------------


def quantile(values, q):
    """Linear-interpolated quantile (numpy's default); None for no values."""
    if not values:
        return None
    xs = sorted(values)
    pos = q * (len(xs) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def stdev(values):
    """Sample standard deviation; None for fewer than two values."""
    if len(values) < 2:
        return None
    m = sum(values) / len(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def summary(values):
    return {
        "n": len(values),
        "min": min(values) if values else None,
        "p5": quantile(values, 0.05),
        "median": quantile(values, 0.5),
        "p95": quantile(values, 0.95),
        "max": max(values) if values else None,
    }


def wrap180(deg):
    """An angle difference wrapped into (−180°, 180°]."""
    d = math.fmod(deg, 360.0)
    if d <= -180.0:
        d += 360.0
    elif d > 180.0:
        d -= 360.0
    return d


def angle_deg(word):
    return (word >> 1) / 64.0


def ang_correct(dist_mm):
    if dist_mm == 0:
        return 0.0
    return math.degrees(math.atan(21.8 * (155.3 - dist_mm) / (155.3 * dist_mm)))


# --- decoding -----------------------------------------------------------------------


def decode(buf):
    """Split a capture into checksum-valid packets.

    Returns (packets, stats). Each packet is a dict with its byte offset, CT, LSN,
    raw FSA/LSA words, samples, and `gap_before`: whether bytes were skipped or a
    checksum failed between the previous valid packet and this one.
    """
    packets = []
    stats = {
        "bytes": len(buf),
        "leading_bytes_skipped": 0,
        "starts_with_scan_reply_header": buf[:7] == bytes.fromhex("a55a0500004081"),
        "bytes_skipped": 0,
        "checksum_failures": 0,
        "checksum_failures_in_sync": 0,
        "truncated_tail_bytes": 0,
    }
    n = len(buf)
    i = 0
    expected = None  # where the next packet starts if the stream is in sync
    gap = False
    while i + HEADER_LEN <= n:
        if buf[i] != 0xAA or buf[i + 1] != 0x55:
            if packets:
                stats["bytes_skipped"] += 1
            else:
                stats["leading_bytes_skipped"] += 1
            gap = True
            i += 1
            continue
        lsn = buf[i + 3]
        need = HEADER_LEN + 2 * lsn
        if i + need > n:
            # The capture ends inside this packet (or this is a false header near the
            # end): nothing more can be checked.
            stats["truncated_tail_bytes"] = n - i
            break
        words = struct.unpack_from("<%dH" % (5 + lsn), buf, i)
        cs = 0
        for k, w in enumerate(words):
            if k != 4:
                cs ^= w
        if lsn == 0 or cs != words[4]:
            stats["checksum_failures"] += 1
            if i == expected:
                stats["checksum_failures_in_sync"] += 1
            gap = True
            if not packets:
                stats["leading_bytes_skipped"] += 1
            else:
                stats["bytes_skipped"] += 1
            i += 1
            continue
        packets.append(
            {
                "offset": i,
                "ct": buf[i + 2],
                "lsn": lsn,
                "fsa": words[2],
                "lsa": words[3],
                "samples": list(words[5:]),
                "gap_before": gap and bool(packets),
            }
        )
        gap = False
        i += need
        expected = i
    if i + HEADER_LEN > n and stats["truncated_tail_bytes"] == 0:
        stats["truncated_tail_bytes"] = n - i
    return packets, stats


def packet_geometry(p):
    """Raw FSA, LSA, diff and along-packet spacing (None for LSN 1) in degrees."""
    fsa = angle_deg(p["fsa"])
    lsa = angle_deg(p["lsa"])
    diff = (lsa - fsa) % 360.0
    spacing = diff / (p["lsn"] - 1) if p["lsn"] > 1 else None
    return fsa, lsa, diff, spacing


def revolutions(packets):
    """Group packet indices by ring start: [(first, end_exclusive, complete)]."""
    starts = [k for k, p in enumerate(packets) if p["ct"] & 1]
    revs = []
    for a, b in zip(starts, starts[1:]):
        # A lost packet anywhere after the ring start, including just before the
        # closing ring start, makes the revolution incomplete.
        complete = not any(packets[k]["gap_before"] for k in range(a + 1, b + 1))
        revs.append((a, b, complete))
    return revs


# --- figures ------------------------------------------------------------------------


def analyse(buf):
    packets, stats = decode(buf)
    geo = [packet_geometry(p) for p in packets]
    revs = revolutions(packets)
    complete = [(a, b) for a, b, ok in revs if ok]
    out = dict(stats)
    out["packets"] = len(packets)
    out["revolutions"] = len(revs)
    out["complete_revolutions"] = len(complete)

    # Samples per revolution and zero shares.
    rev_samples = [sum(packets[k]["lsn"] for k in range(a, b)) for a, b in complete]
    rev_zero_frac = []
    for a, b in complete:
        s = [v for k in range(a, b) for v in packets[k]["samples"]]
        rev_zero_frac.append(sum(1 for v in s if v == 0) / len(s))
    med = quantile(rev_samples, 0.5)
    out["samples_per_rev"] = summary(rev_samples)
    out["samples_per_rev_series"] = rev_samples

    # The usual ring-start angle: the median FSA of the ring-start packets.
    ring = [k for k, p in enumerate(packets) if p["ct"] & 1]
    ring_fsa = [geo[k][0] for k in ring]
    usual = quantile(ring_fsa, 0.5)

    def usual_start(k):
        return usual is not None and abs(wrap180(geo[k][0] - usual)) <= USUAL_RING_START_TOL_DEG

    steady = []  # indices into `complete`
    for j, (a, b) in enumerate(complete):
        if (
            med
            and abs(rev_samples[j] - med) <= STEADY_BAND * med
            and usual_start(a)
            and usual_start(b)
        ):
            steady.append(j)
    steady_samples = [rev_samples[j] for j in steady]
    out["steady_revolutions"] = len(steady)
    out["steady_samples_per_rev"] = summary(steady_samples)

    all_samples = [v for p in packets for v in p["samples"]]
    rev_sample_total = sum(rev_samples)
    rev_zero_total = sum(
        1 for a, b in complete for k in range(a, b) for v in packets[k]["samples"] if v == 0
    )
    out["zero_fraction_all_packets"] = (
        sum(1 for v in all_samples if v == 0) / len(all_samples) if all_samples else None
    )
    out["zero_fraction_complete_revs"] = (
        rev_zero_total / rev_sample_total if rev_sample_total else None
    )
    out["zero_fraction_per_rev"] = summary(rev_zero_frac)

    out["rev_rate_hz"] = summary([SAMPLE_RATE_HZ / s for s in rev_samples])
    out["steady_rev_rate_hz"] = summary([SAMPLE_RATE_HZ / s for s in steady_samples])

    # Samples per packet.
    lsn_counts = Counter(p["lsn"] for p in packets)
    out["lsn_most_common"] = [
        {"lsn": v, "packets": c, "share": c / len(packets)} for v, c in lsn_counts.most_common(8)
    ]
    out["lsn_over_80"] = sum(1 for p in packets if p["lsn"] > MAX_LSN)
    out["check_bit_clear"] = sum(1 for p in packets if not (p["fsa"] & 1 and p["lsa"] & 1))

    # Along-packet spacing (raw angles) and backwards packets.
    spacings = [g[3] for g in geo if g[3] is not None]
    # Packets whose LSA lies behind FSA: the mod-360 diff then exceeds half a turn.
    backwards = [k for k, g in enumerate(geo) if g[3] is not None and g[2] > 180.0]
    fwd_spacings = [
        g[3] for k, g in enumerate(geo) if g[3] is not None and g[2] <= 180.0
    ]
    out["spacing_deg"] = summary(fwd_spacings)
    out["spacing_deg"]["std"] = stdev(fwd_spacings)
    out["spacing_deg_lsn40"] = summary(
        [g[3] for p, g in zip(packets, geo) if p["lsn"] == 40 and g[2] <= 180.0]
    )
    out["raw_backwards_packets"] = len(backwards)
    out["raw_backwards_examples"] = [
        {"offset": packets[k]["offset"], "lsn": packets[k]["lsn"],
         "fsa_deg": geo[k][0], "lsa_deg": geo[k][1]}
        for k in backwards[:5]
    ]
    med_spacing = out["spacing_deg"]["median"]
    out["rate_from_spacing_hz"] = (
        SAMPLE_RATE_HZ * med_spacing / 360.0 if med_spacing else None
    )
    out["spacing_times_median_samples_deg"] = (
        med_spacing * med if med_spacing and med else None
    )

    # Corrected angles going backwards inside a packet (both samples non-zero).
    corr_back_pairs = 0
    corr_back_packets = 0
    corr_back_steady = 0
    pairs = 0
    in_steady = set(k for j in steady for k in range(*complete[j]))
    for idx, (p, g) in enumerate(zip(packets, geo)):
        if g[3] is None or g[2] > 180.0:
            continue
        hit = False
        s = p["samples"]
        for i in range(1, len(s)):
            if s[i - 1] == 0 or s[i] == 0:
                continue
            pairs += 1
            d0, d1 = s[i - 1] / 4.0, s[i] / 4.0
            step = g[3] + ang_correct(d1) - ang_correct(d0)
            if step < 0:
                corr_back_pairs += 1
                corr_back_steady += idx in in_steady
                hit = True
        corr_back_packets += hit
    out["corrected_backwards_pairs"] = corr_back_pairs
    out["corrected_backwards_pair_share"] = corr_back_pairs / pairs if pairs else None
    out["corrected_backwards_packets"] = corr_back_packets
    out["corrected_backwards_pairs_in_steady_revs"] = corr_back_steady

    # Packet-to-packet jumps between ordinary packets.
    ratios = []
    jumps = []
    for k in range(len(packets) - 1):
        p, q = packets[k], packets[k + 1]
        if q["gap_before"] or p["ct"] & 1 or q["ct"] & 1:
            continue
        if geo[k][3] is None or geo[k][3] <= 0 or geo[k][2] > 180.0:
            continue
        jump = wrap180(geo[k + 1][0] - geo[k][1])
        jumps.append(jump)
        ratios.append(jump / geo[k][3])
    out["jump_deg"] = summary(jumps)
    out["jump_over_spacing"] = summary(ratios)
    out["jump_continues_share"] = (
        sum(1 for r in ratios if 0.5 <= r <= 1.5) / len(ratios) if ratios else None
    )
    out["jump_gap_share"] = sum(1 for r in ratios if r > 1.5) / len(ratios) if ratios else None
    out["jump_overlap_share"] = sum(1 for r in ratios if r < 0.5) / len(ratios) if ratios else None

    # Uncovered angle per steady revolution: every transition inside it, the ring
    # start's included, using the spacing of the packet before (or after, for LSN 1).
    def local_spacing(k):
        for j in (k, k + 1, k - 1):
            if 0 <= j < len(geo) and geo[j][3] and geo[j][2] <= 180.0:
                return geo[j][3]
        return med_spacing

    def sweep(a, b):
        """(uncovered angle, angle swept) from ring start a up to ring start b."""
        g_sum = 0.0
        span = 0.0
        for k in range(a, b):
            span += geo[k][2] if geo[k][2] <= 180.0 else 0.0
            jump = wrap180(geo[k + 1][0] - geo[k][1])
            g_sum += max(0.0, jump - local_spacing(k))
            span += jump
        return g_sum, span

    sweeps = [sweep(*complete[j]) for j in steady]
    out["gap_per_steady_rev_deg"] = summary([g for g, _ in sweeps])
    out["angle_swept_per_steady_rev_deg"] = summary([s for _, s in sweeps])
    # Revolutions off the median: one sweeping ~720° missed a ring start, one
    # sweeping ~360° was a slow (spin-up) or fast revolution, less than 360° an early
    # ring start.
    out["off_median_revs"] = []
    for j, (a, b) in enumerate(complete):
        if med and abs(rev_samples[j] - med) > STEADY_BAND * med:
            g, s = sweep(a, b)
            out["off_median_revs"].append(
                {"index": j, "samples": rev_samples[j], "start_fsa_deg": geo[a][0],
                 "swept_deg": s, "uncovered_deg": g}
            )

    # Ring-start packets.
    out["ring_start_packets"] = len(ring)
    out["ring_start_lsn"] = dict(Counter(packets[k]["lsn"] for k in ring))
    out["ring_start_fsa_deg"] = summary(ring_fsa)
    out["ring_start_fsa_first_deg"] = ring_fsa[0] if ring_fsa else None
    out["ring_start_first_offset"] = packets[ring[0]]["offset"] if ring else None
    into, outof = [], []
    for k in ring:
        if k > 0 and not packets[k]["gap_before"]:
            into.append(wrap180(geo[k][0] - geo[k - 1][1]) / local_spacing(k - 1))
        if k + 1 < len(packets) and not packets[k + 1]["gap_before"]:
            outof.append(wrap180(geo[k + 1][0] - geo[k][0]) / local_spacing(k + 1))
    out["ring_start_jump_in_over_spacing"] = summary(into)
    out["ring_start_jump_out_over_spacing"] = summary(outof)
    out["ring_start_zero_sample_share"] = (
        sum(1 for k in ring for v in packets[k]["samples"] if v == 0)
        / sum(packets[k]["lsn"] for k in ring)
        if ring
        else None
    )

    # Revolution anomalies.
    out["revs_over_1_5x_median"] = sum(1 for s in rev_samples if med and s > 1.5 * med)
    out["revs_under_0_5x_median"] = sum(1 for s in rev_samples if med and s < 0.5 * med)

    # Drift: adjacent steady revolutions only.
    diffs = []
    num = 0.0
    steady_set = set(steady)
    m = sum(steady_samples) / len(steady_samples) if steady_samples else 0.0
    for j in steady:
        if j + 1 in steady_set and complete[j][1] == complete[j + 1][0]:
            diffs.append(rev_samples[j + 1] - rev_samples[j])
            num += (rev_samples[j] - m) * (rev_samples[j + 1] - m)
    den = sum((s - m) ** 2 for s in steady_samples)
    out["drift_successive_diff_std"] = stdev(diffs)
    out["drift_successive_diff_mean"] = sum(diffs) / len(diffs) if diffs else None
    out["drift_series_std"] = stdev(steady_samples)
    out["drift_lag1_autocorr"] = num / den if den and diffs else None
    out["drift_pairs"] = len(diffs)

    # Zero runs and their neighbours, over the stream broken at lost bytes.
    segments = []
    for p in packets:
        if p["gap_before"] or not segments:
            segments.append([])
        segments[-1].extend(p["samples"])
    run_lengths = []
    zero_nb = []  # neighbour distance (mm) per zero sample, where one exists
    run_edge = []  # per zero run with both neighbours: is it at a depth edge?
    pair_edge = []  # per consecutive non-zero pair: is it a depth edge?
    pair_step = []  # per consecutive non-zero pair: |Δd| / min(d)
    nonzero_mm = []
    for seg in segments:
        i = 0
        while i < len(seg):
            if seg[i] != 0:
                nonzero_mm.append(seg[i] / 4.0)
                if i + 1 < len(seg) and seg[i + 1] != 0:
                    a, b = seg[i] / 4.0, seg[i + 1] / 4.0
                    pair_edge.append(abs(a - b) > EDGE_RATIO * min(a, b))
                    pair_step.append(abs(a - b) / min(a, b))
                i += 1
                continue
            j = i
            while j < len(seg) and seg[j] == 0:
                j += 1
            run_lengths.append(j - i)
            before = seg[i - 1] / 4.0 if i > 0 else None
            after = seg[j] / 4.0 if j < len(seg) else None
            nbs = [d for d in (before, after) if d is not None]
            if nbs:
                zero_nb.extend([min(nbs)] * (j - i))
            if before is not None and after is not None:
                run_edge.append(abs(before - after) > EDGE_RATIO * min(before, after))
            i = j
    zeros = sum(run_lengths)
    out["zero_samples"] = zeros
    out["zero_runs"] = len(run_lengths)
    out["zero_share_isolated"] = (
        sum(1 for r in run_lengths if r == 1) / zeros if zeros else None
    )
    out["zero_share_in_runs"] = (
        sum(r for r in run_lengths if r >= 2) / zeros if zeros else None
    )
    out["zero_run_length"] = summary(run_lengths)
    out["zero_run_length_mean"] = zeros / len(run_lengths) if run_lengths else None
    out["zero_neighbour_mm"] = summary(zero_nb)
    out["nonzero_range_mm"] = summary(nonzero_mm)
    bins = []
    for lo, hi in zip(RANGE_BINS_MM, RANGE_BINS_MM[1:]):
        z = sum(1 for d in zero_nb if lo <= d < hi)
        nz = sum(1 for d in nonzero_mm if lo <= d < hi)
        bins.append(
            {
                "lo_mm": lo,
                "hi_mm": hi if hi != math.inf else None,
                "zeros": z,
                "nonzero": nz,
                "zero_rate": z / (z + nz) if z + nz else None,
            }
        )
    out["zero_rate_by_neighbour_range"] = bins
    out["zero_runs_at_edge_share"] = sum(run_edge) / len(run_edge) if run_edge else None
    out["nonzero_pairs_at_edge_share"] = sum(pair_edge) / len(pair_edge) if pair_edge else None
    out["nonzero_pair_relative_step"] = {
        "p99": quantile(pair_step, 0.99),
        "p999": quantile(pair_step, 0.999),
        "max": max(pair_step) if pair_step else None,
    }
    return out


# --- output -------------------------------------------------------------------------


def fmt(v, digits=3):
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v == int(v) and abs(v) >= 100:
            return str(int(v))
        return f"{v:.{digits}g}" if abs(v) < 1e-3 and v != 0 else f"{v:.{digits}f}".rstrip("0").rstrip(".")
    return str(v)


def five(s, digits=3):
    keys = ["min", "p5", "median", "p95", "max"]
    return " / ".join(fmt(s[k], digits) for k in keys)


def pct(v):
    return "–" if v is None else f"{100 * v:.1f} %"


def markdown(results):
    names = list(results)
    rows = []

    def row(label, f):
        rows.append([label] + [f(results[n]) for n in names])

    row("bytes", lambda r: fmt(r["bytes"]))
    row("starts with scan reply `A5 5A 05 00 00 40 81`", lambda r: fmt(r["starts_with_scan_reply_header"]))
    row("leading bytes skipped", lambda r: fmt(r["leading_bytes_skipped"]))
    row("packets (checksum ok)", lambda r: fmt(r["packets"]))
    row("checksum failures (in sync)", lambda r: f'{r["checksum_failures"]} ({r["checksum_failures_in_sync"]})')
    row("bytes skipped between packets", lambda r: fmt(r["bytes_skipped"]))
    row("truncated tail bytes", lambda r: fmt(r["truncated_tail_bytes"]))
    row("LSN > 80 / check bit clear", lambda r: f'{r["lsn_over_80"]} / {r["check_bit_clear"]}')
    row("revolutions (complete)", lambda r: f'{r["revolutions"]} ({r["complete_revolutions"]})')
    row("samples/rev min / p5 / median / p95 / max", lambda r: five(r["samples_per_rev"], 4))
    row("steady revolutions", lambda r: fmt(r["steady_revolutions"]))
    row("steady samples/rev min / p5 / median / p95 / max", lambda r: five(r["steady_samples_per_rev"], 4))
    row("samples/rev series", lambda r: " ".join(map(str, r["samples_per_rev_series"])))
    row("rev rate Hz (5000/samples) min / p5 / median / p95 / max", lambda r: five(r["rev_rate_hz"]))
    row("steady rev rate Hz min / p5 / median / p95 / max", lambda r: five(r["steady_rev_rate_hz"]))
    row("rate from spacing Hz (5000·spacing/360)", lambda r: fmt(r["rate_from_spacing_hz"]))
    row("median spacing × median samples/rev (°)", lambda r: fmt(r["spacing_times_median_samples_deg"], 4))
    row("zero fraction: all packets / complete revs", lambda r: f'{pct(r["zero_fraction_all_packets"])} / {pct(r["zero_fraction_complete_revs"])}')
    row("zero fraction per rev p5 / median / p95",
        lambda r: " / ".join(pct(r["zero_fraction_per_rev"][k]) for k in ("p5", "median", "p95")))
    row("LSN most common (share)",
        lambda r: ", ".join(f'{e["lsn"]} ({100 * e["share"]:.1f} %)' for e in r["lsn_most_common"][:6]))
    row("spacing ° min / p5 / median / p95 / max", lambda r: five(r["spacing_deg"], 4))
    row("spacing ° std", lambda r: fmt(r["spacing_deg"]["std"], 4))
    row("spacing ° of LSN-40 packets p5 / median / p95",
        lambda r: " / ".join(fmt(r["spacing_deg_lsn40"][k], 4) for k in ("p5", "median", "p95")))
    row("jump LSA→next FSA ° p5 / median / p95",
        lambda r: " / ".join(fmt(r["jump_deg"][k], 4) for k in ("p5", "median", "p95")))
    row("jump / spacing p5 / median / p95",
        lambda r: " / ".join(fmt(r["jump_over_spacing"][k]) for k in ("p5", "median", "p95")))
    row("jump / spacing in 0.5–1.5 (continues) / > 1.5 (gap) / < 0.5",
        lambda r: f'{pct(r["jump_continues_share"])} / {pct(r["jump_gap_share"])} / {pct(r["jump_overlap_share"])}')
    row("uncovered angle per steady rev ° min / p5 / median / p95 / max", lambda r: five(r["gap_per_steady_rev_deg"]))
    row("angle swept per steady rev ° median", lambda r: fmt(r["angle_swept_per_steady_rev_deg"]["median"], 4))
    row("drift: std of successive diffs (samples)", lambda r: fmt(r["drift_successive_diff_std"]))
    row("drift: std of samples/rev series", lambda r: fmt(r["drift_series_std"]))
    row("drift: lag-1 autocorrelation (pairs)", lambda r: f'{fmt(r["drift_lag1_autocorr"])} ({r["drift_pairs"]})')
    row("revs > 1.5× median (missed ring start?)", lambda r: fmt(r["revs_over_1_5x_median"]))
    row("revs < 0.5× median", lambda r: fmt(r["revs_under_0_5x_median"]))
    row("revs off median by > 5 %: index, samples, start FSA °, swept °",
        lambda r: "; ".join(f'#{e["index"]} {e["samples"]} @{e["start_fsa_deg"]:.1f} {e["swept_deg"]:.0f}°'
                            for e in r["off_median_revs"]) or "–")
    row("packets with raw angles backwards", lambda r: fmt(r["raw_backwards_packets"]))
    row("non-zero pairs with corrected angles backwards (share, packets)",
        lambda r: f'{r["corrected_backwards_pairs"]} ({pct(r["corrected_backwards_pair_share"])}, {r["corrected_backwards_packets"]})')
    row("… of them in steady revs", lambda r: fmt(r["corrected_backwards_pairs_in_steady_revs"]))
    row("ring-start packets", lambda r: fmt(r["ring_start_packets"]))
    row("ring-start LSN values (count)", lambda r: ", ".join(f"{k} ({v})" for k, v in sorted(r["ring_start_lsn"].items())))
    row("ring-start FSA ° first", lambda r: fmt(r["ring_start_fsa_first_deg"], 4))
    row("ring-start FSA ° min / p5 / median / p95 / max", lambda r: five(r["ring_start_fsa_deg"], 4))
    row("ring-start jump in / spacing (median)", lambda r: fmt(r["ring_start_jump_in_over_spacing"]["median"]))
    row("ring-start jump out / spacing (median)", lambda r: fmt(r["ring_start_jump_out_over_spacing"]["median"]))
    row("ring-start samples that are zero", lambda r: pct(r["ring_start_zero_sample_share"]))
    row("zero samples / zero runs", lambda r: f'{r["zero_samples"]} / {r["zero_runs"]}')
    row("zeros isolated / in runs ≥ 2", lambda r: f'{pct(r["zero_share_isolated"])} / {pct(r["zero_share_in_runs"])}')
    row("zero run length median / p95 / max (mean)",
        lambda r: f'{fmt(r["zero_run_length"]["median"])} / {fmt(r["zero_run_length"]["p95"])} / {fmt(r["zero_run_length"]["max"])} ({fmt(r["zero_run_length_mean"])})')
    row("zero neighbour range mm p5 / median / p95",
        lambda r: " / ".join(fmt(r["zero_neighbour_mm"][k], 4) for k in ("p5", "median", "p95")))
    row("non-zero range mm p5 / median / p95",
        lambda r: " / ".join(fmt(r["nonzero_range_mm"][k], 4) for k in ("p5", "median", "p95")))
    row(f"zero runs at a depth edge (> {EDGE_RATIO:.0%}) / non-zero pairs at one",
        lambda r: f'{pct(r["zero_runs_at_edge_share"])} / {pct(r["nonzero_pairs_at_edge_share"])}')
    row("non-zero neighbours' relative step p99 / p99.9 / max",
        lambda r: " / ".join(pct(r["nonzero_pair_relative_step"][k]) for k in ("p99", "p999", "max")))

    def table(header, body):
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        return "\n".join(lines)

    text = ["## X4 captures: sampling figures", "", table(["figure"] + names, rows), ""]

    # Zero rate against the neighbour range, one column per capture.
    brow = []
    for bi, b in enumerate(results[names[0]]["zero_rate_by_neighbour_range"]):
        hi = f'{b["hi_mm"]}' if b["hi_mm"] is not None else "∞"
        cells = []
        for n in names:
            e = results[n]["zero_rate_by_neighbour_range"][bi]
            cells.append(f'{pct(e["zero_rate"])} ({e["zeros"]} / {e["nonzero"]})')
        brow.append([f'{b["lo_mm"]}–{hi} mm'] + cells)
    text += [
        "## Zero rate by neighbour range (zeros with neighbour in bin / non-zero samples in bin)",
        "",
        table(["neighbour range"] + names, brow),
        "",
    ]
    return "\n".join(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("captures", nargs="+", type=pathlib.Path)
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args()
    results = {}
    for path in args.captures:
        name = path.name
        if name in results:  # two captures of the same name from different folders
            name = str(path)
        results[name] = analyse(path.read_bytes())
    if args.json:

        def clean(o):
            # JSON has no infinity; ranges open above are written as null already.
            if isinstance(o, float) and not math.isfinite(o):
                return None
            if isinstance(o, dict):
                return {k: clean(v) for k, v in o.items()}
            if isinstance(o, list):
                return [clean(v) for v in o]
            return o

        json.dump(clean(results), sys.stdout, indent=2)
        print()
    else:
        print(markdown(results))


if __name__ == "__main__":
    main()
