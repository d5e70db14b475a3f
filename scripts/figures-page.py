#!/usr/bin/python3
"""Write FIG_DIR/index.html: every figure of the experiment graph with its caption, grouped as the
source's figures are (fields, training, sample episodes, mean error over 30 starts), then what the
source lacks, and the comparison table. Fails (exit 1) naming any figure that is missing.

usage: figures-page.py FIG_DIR --table COMPARISON.md FIGURE.png [FIGURE.png ...]
"""
import argparse
import html
import os
import re
import sys

SECTIONS = [
    ("field-", "The fields", "the true field {0} at k = 0, 150 and 300 (row 0 at the top; the source's Figs. 7-9)"),
    ("training-", "Training", "return per training episode of the fast model trained on {0}, with its moving mean "
                              "(the source's Figs. 10-12)"),
    ("episode-", "Sample episodes", "the full algorithm (dqn, smoother) on {0}: true against reconstructed field at "
                                    "three steps with the trajectory (white: DQN control, orange: identification, red "
                                    "dashed: transit), view scope, detections and destinations; e_M(k) of this "
                                    "episode; the identified theta and v (the source's Figs. 19-30)"),
    ("band-", "Mean mapping error over 30 starts", "{0}: mean e_M/sum|z| with its min-max band over the starts, dqn "
                                                   "with the source's insert reconstruction and with the smoother "
                                                   "(the source's Figs. 31-33, 40-41)"),
    ("planners-", "Every planner", "{0}: the mean e_M/sum|z|(k) of every planner with the smoother, on one axis"),
    ("insert-smoother-", "Insert against smoother", "{0}: every planner's mean e_M/sum|z|(k), smoother solid, "
                                                    "the source's insert dashed"),
    ("recon-", "Insert against smoother, one episode", "{0}, one dqn start: true field, insert, smoother and the "
                                                       "smoother's uncertainty at three steps"),
    ("identification", "Identification", "the final |v_hat - v| and |theta_hat - theta|/theta per planner and "
                                         "reconstruction, all fields pooled (dashed: the 0.05 and 10 % thresholds)"),
    ("calibration", "Calibration", "share of cells within +-2 sd of the smoother's map at each uncertainty step, per "
                                   "planner (target band 0.90-0.98)"),
]


def caption(name):
    stem = name[:-4]
    for prefix, section, text in SECTIONS:
        if stem.startswith(prefix):
            rest = stem[len(prefix):]
            m = re.match(r"(.*)-(\d{3})$", rest)
            if prefix == "episode-" and m:
                return section, text.format(m.group(1)) + f" (start {int(m.group(2))})"
            return section, text.format(rest)
    return "Other", stem


def table_html(md):
    """The comparison table (recon-eval --table Markdown) as an HTML table."""
    rows = [l.strip().strip("|").split(" | ") for l in md.splitlines() if l.startswith("|")]
    if len(rows) < 2:
        return "<p>(no comparison table)</p>"
    head, body = rows[0], rows[2:]
    out = ["<table>", "<tr>" + "".join(f"<th>{html.escape(c.replace(chr(92), ''))}</th>" for c in head) + "</tr>"]
    for r in body:
        out.append("<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("fig_dir")
    ap.add_argument("--table", required=True)
    ap.add_argument("figures", nargs="+")
    a = ap.parse_args()
    missing = [f for f in a.figures if not os.path.isfile(os.path.join(a.fig_dir, f))]
    if missing:
        sys.exit(f"figures-page: {a.fig_dir}: missing {', '.join(missing)}")
    try:
        md = open(a.table, encoding="utf-8").read()
    except OSError as e:
        sys.exit(f"figures-page: {a.table}: {e.strerror}")
    groups = {}
    for f in a.figures:
        section, text = caption(f)
        groups.setdefault(section, []).append((f, text))
    order = [s for _, s, _ in SECTIONS] + ["Other"]
    parts = ["<!doctype html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">",
             "<title>adfield: results</title>",
             "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}figure{display:inline-block;"
             "margin:8px;vertical-align:top;max-width:580px}img{max-width:100%}figcaption{font-size:90%}"
             "table{border-collapse:collapse;font-size:80%}td,th{border:1px solid #ccc;padding:2px 5px}</style>",
             "</head><body>", "<h1>adfield: the experiment graph's results</h1>",
             "<p>Made by <code>make thesis</code> from the files under <code>data/</code> "
             "(docs/experiments.md); the numbers beside the source's are in docs/results.md.</p>"]
    toc = [s for s in order if s in groups]
    parts.append("<ul>" + "".join(f"<li><a href=\"#s{i}\">{html.escape(s)}</a></li>" for i, s in enumerate(toc)) +
                 "<li><a href=\"#table\">The comparison table</a></li></ul>")
    for i, s in enumerate(toc):
        parts.append(f"<h2 id=\"s{i}\">{html.escape(s)}</h2>")
        for f, text in groups[s]:
            parts.append(f"<figure><a href=\"{html.escape(f)}\"><img src=\"{html.escape(f)}\" alt=\"{html.escape(f)}\">"
                         f"</a><figcaption>{html.escape(text)}</figcaption></figure>")
    parts += ["<h2 id=\"table\">The comparison table</h2>",
              "<p>30 starts per row, seed 1; final and area columns are e_M/sum|z|; shares of episodes; "
              "coverage of the +-2 sd band at the last step; docs/experiments.md defines every column.</p>",
              table_html(md),
              # For scripts/check-page.sh: after loading, the page states how many images decoded.
              "<p id=\"image-check\"></p>",
              "<script>window.addEventListener('load', function () {"
              " var imgs = document.images, ok = 0, bad = [];"
              " for (var i = 0; i < imgs.length; i++) {"
              "  if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; else bad.push(imgs[i].getAttribute('src')); }"
              " document.getElementById('image-check').textContent ="
              "  'images loaded: ' + ok + ' of ' + imgs.length + (bad.length ? '; broken: ' + bad.join(' ') : '');"
              "});</script>",
              "</body></html>"]
    out = os.path.join(a.fig_dir, "index.html")
    tmp = out + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write("\n".join(parts) + "\n")
    os.replace(tmp, out)
    print(f"figures-page: {out} ({len(a.figures)} figures)")


if __name__ == "__main__":
    main()
