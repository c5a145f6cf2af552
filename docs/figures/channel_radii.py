"""Draws docs/figures/channel_radii.svg: the logical range (neighbours) against the radio's reach.
Run: /usr/bin/python3 docs/figures/channel_radii.py"""
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6.2, 4.6))
ax.set_aspect("equal")
ax.add_patch(plt.Circle((0, 0), 3.0, color="#d9e7f5", zorder=0))
ax.add_patch(plt.Circle((0, 0), 3.0, fill=False, ls="--", color="#3a6ea5"))
ax.add_patch(plt.Circle((0, 0), 1.0, color="#f7dcc4", zorder=1))
ax.add_patch(plt.Circle((0, 0), 1.0, fill=False, color="#c0611b"))
pts = {"i": (0, 0), "j": (0.7, 0.3), "k": (-0.5, -0.6), "m": (2.0, 1.3), "n": (-2.3, 0.9)}
for name, (x, y) in pts.items():
    colour = "black" if name == "i" else ("#c0611b" if name in "jk" else "#3a6ea5")
    ax.plot(x, y, "o", color=colour, ms=7)
    ax.annotate(name, (x, y), xytext=(5, 4), textcoords="offset points")
ax.annotate("logical range $\\delta$ = range_m:\nneighbours (beacons heard)", (0.0, -1.0), xytext=(0.6, -2.6),
            arrowprops=dict(arrowstyle="->", color="#c0611b"), color="#c0611b", fontsize=8)
ax.annotate("radio reach (not to scale: ~60 m in paper_wifi):\nframes detected, the air busy, interference",
            (2.1, -2.1), xytext=(1.2, -3.45), arrowprops=dict(arrowstyle="->", color="#3a6ea5"), color="#3a6ea5", fontsize=8)
ax.set_xlim(-3.6, 5.6)
ax.set_ylim(-3.6, 3.4)
ax.set_title("Neighbours stay logical: j and k are i's neighbours; m and n are not,\n"
             "but their frames occupy i's air and can collide with j's", fontsize=9)
ax.set_xlabel("x (m)")
ax.set_ylabel("y (m)")
fig.tight_layout()
fig.savefig("docs/figures/channel_radii.svg")
