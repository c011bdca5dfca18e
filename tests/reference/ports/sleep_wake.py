"""Runs the vehicle of lucasrijllart/Sleep-Wake, from its own code, and writes its trajectory.

    python3 sleep_wake.py REPO OUT.csv

REPO is a checkout of https://github.com/lucasrijllart/Sleep-Wake at commit
73e98b746ce3c72dbdeafedbea8500a3a90c19a6, with pygame installed (2.6.1 was used). Its
`SimulatorPackage/Vehicle.py` and `Light.py` are imported and stepped exactly as its
`Simulator.run_simulation` steps them, with the start that `Simulator.run` uses when nothing is
random (vehicle at (200, 200), angle 0; light at (400, 400)), for its 500 iterations, without a
window. Nothing of that repository is copied here; this script only drives it.

OUT gets `t,x,y,bearing` for t = 0..499, in the repository's own frame (screen pixels, y down),
each float in shortest round-trip form.
"""

import os
import sys


def main() -> int:
    repo, out = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    package = os.path.join(repo, "SimulatorPackage")
    os.chdir(package)  # the sprites load their images relative to it
    sys.path.insert(0, repo)
    import pygame
    from SimulatorPackage.Light import Light
    from SimulatorPackage.Vehicle import Vehicle

    pygame.init()
    screen = pygame.Surface((1280, 720))
    vehicle = Vehicle(screen, [200, 200], 0)
    light = Light([400, 400])
    sprites = pygame.sprite.RenderPlain(vehicle, light)
    iterations = 500
    for t in range(1, iterations):
        sprites.update(t, light.pos)
    with open(out, "w") as f:
        f.write("t,x,y,bearing\n")
        for t, ((x, y), b) in enumerate(zip(vehicle.pos, vehicle.bearing)):
            f.write(f"{t},{float(x)!r},{float(y)!r},{float(b)!r}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
