"""Runs Vehicle 2 of Gokulos/Braitenberg-Vehicles--Using-Pygame, from its own code, and
writes its trajectory.

    python3 gokulos_vehicle2.py REPO OUT.csv

REPO is a checkout of https://github.com/Gokulos/Braitenberg-Vehicles--Using-Pygame at commit
61999a1b6223d0bff08ca61c62a46302071c6687, with pygame installed (2.6.1 was used). The file
`Vehicle 2/Vehicle_2.py` defines its classes and then runs a window loop forever from a random
start; this script executes the file's own text up to that loop (its classes and constants,
unchanged), without a window, and then steps its `Vehicle` as the loop does (the collision
check with the sun, then `move`) from the fixed start (520, 380), direction 40 degrees, for 120
steps, before the vehicle first reaches an edge. Nothing of that repository is copied here;
this script only drives it.

OUT gets `t,x,y,direction` for t = 0..120, in the repository's own frame (screen pixels, y
down, direction in degrees), each float in shortest round-trip form.
"""

import os
import sys

STEPS = 120


def main() -> int:
    repo, out = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    source_path = os.path.join(repo, "Vehicle 2", "Vehicle_2.py")
    with open(source_path) as f:
        source = f.read()
    loop = source.index("sun = Circle(")
    scope = {"__name__": "vehicle_2"}
    exec(compile(source[:loop], source_path, "exec"), scope)
    sun = scope["Circle"]((scope["WIDTH"] // 2, scope["HEIGHT"] // 2), radius=30,
                          color=scope["YELLOW"])
    vehicle = scope["Vehicle"]((520, 380), 40, radius=30)
    rows = [(vehicle.position.x, vehicle.position.y, vehicle.direction)]
    for _ in range(STEPS):
        if scope["check_collision"](vehicle, sun):
            raise SystemExit("the vehicle reached the sun, which the port does not model")
        vehicle.move(sun.position)
        rows.append((vehicle.position.x, vehicle.position.y, vehicle.direction))
    with open(out, "w") as f:
        f.write("t,x,y,direction\n")
        for t, (x, y, d) in enumerate(rows):
            f.write(f"{t},{float(x)!r},{float(y)!r},{float(d)!r}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
