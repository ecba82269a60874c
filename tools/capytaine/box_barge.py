"""Hydrodynamic database of a box barge by Capytaine (BEM, linear potential flow).

Computes, for a box of length L, beam B, depth D floating at draft T in deep water, the
added mass A(omega) and radiation damping B(omega) (6x6, about the platform origin: on
the waterline, midships, x forward, y to port, z up), the added mass at infinite
frequency, the hydrostatic stiffness of the hull (buoyancy and the given KG), and the
first-order wave excitation force per metre of wave amplitude for each heading, and
writes them in knuckle's hydrodynamic database format (docs/vessels.md):

    python tools/capytaine/box_barge.py --out vessels/lab-barge.hydro.json

The defaults are the lab barge of vessels/lab-barge.toml. Phases are knuckle's
convention: with the wave elevation at the origin zeta(t) = a cos(omega t), the force is
F(t) = a |X| cos(omega t + phase); Capytaine's complex amplitudes are for
exp(-i omega t), so phase = -arg(X). A heading of 0 deg is a wave travelling along +x
(from astern), 90 deg along +y (from starboard), as Capytaine's wave_direction.

Deterministic: the same version of Capytaine and the same arguments give the same file.
"""

import argparse
import json
import math
import sys

import numpy as np
import xarray as xr
import capytaine as cpt

DOFS = ["Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw"]


def main(argv=None):
    compute(argv)


def compute(argv=None):
    """Computes and writes the database (see the module documentation); returns
    Capytaine's dataset."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--length", type=float, default=3.2, help="L [m]")
    p.add_argument("--beam", type=float, default=0.72, help="B [m]")
    p.add_argument("--depth", type=float, default=0.30, help="hull depth D [m]")
    p.add_argument("--draft", type=float, default=0.24, help="T [m]")
    p.add_argument("--kg", type=float, default=0.26, help="KG above the keel [m], crane included")
    p.add_argument("--rho", type=float, default=1000.0, help="water density [kg/m^3]")
    p.add_argument("--g", type=float, default=9.81, help="gravity [m/s^2]")
    p.add_argument("--panel", type=float, default=0.1, help="panel size [m]")
    p.add_argument("--omega", default="0.5:12:0.25", help="frequencies start:stop:step [rad/s]")
    p.add_argument("--headings", default="0,45,90,135,180", help="wave headings [deg]")
    p.add_argument("--out", required=True, help="the database file to write (JSON)")
    a = p.parse_args(argv)

    start, stop, step = (float(v) for v in a.omega.split(":"))
    omegas = np.round(np.arange(start, stop + step / 2, step), 10)
    headings = [float(h) for h in a.headings.split(",")]

    L, B, D, T = a.length, a.beam, a.depth, a.draft
    res = (max(1, round(L / a.panel)), max(1, round(B / a.panel)), max(1, round(D / a.panel)))
    hull = cpt.mesh_parallelepiped(size=(L, B, D), center=(0, 0, D / 2 - T), resolution=res, name="hull")
    hull = hull.immersed_part()
    # An interior lid below the waterline removes the irregular frequencies of a box
    # (../shared/design/sea-notes.md: the automatic lid was not enough on this draft).
    lid = hull.generate_lid(z=-min(0.05, T / 4))
    displaced = L * B * T
    mass = a.rho * displaced
    cog = (0.0, 0.0, a.kg - T)
    body = cpt.FloatingBody(
        mesh=hull,
        lid_mesh=lid,
        dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)),
        center_of_mass=cog,
        mass=mass,
        name="box_barge",
    )
    stiffness = body.compute_hydrostatic_stiffness(rho=a.rho, g=a.g)

    solver = cpt.BEMSolver()
    test = xr.Dataset(
        coords={
            "omega": omegas,
            "wave_direction": np.radians(headings),
            "radiating_dof": DOFS,
            "water_depth": [np.inf],
            "rho": [a.rho],
            "g": [a.g],
        }
    )
    ds = solver.fill_dataset(test, body, hydrostatics=False)
    inf = solver.fill_dataset(
        xr.Dataset(coords={"omega": [np.inf], "radiating_dof": DOFS, "water_depth": [np.inf], "rho": [a.rho], "g": [a.g]}),
        body,
        hydrostatics=False,
    )

    def matrix(da):
        return [[float(da.sel(influenced_dof=i, radiating_dof=j)) for j in DOFS] for i in DOFS]

    added = [matrix(ds.added_mass.sel(omega=w)) for w in omegas]
    damping = [matrix(ds.radiation_damping.sel(omega=w)) for w in omegas]
    added_inf = matrix(inf.added_mass.isel(omega=0))
    exc = ds.Froude_Krylov_force + ds.diffraction_force
    excitation = []
    for h in headings:
        rows = []
        for w in omegas:
            x = exc.sel(omega=w, wave_direction=math.radians(h))
            rows.append(
                {
                    "amplitude": [float(abs(complex(x.sel(influenced_dof=d)))) for d in DOFS],
                    "phase_rad": [float(-np.angle(complex(x.sel(influenced_dof=d)))) for d in DOFS],
                }
            )
        excitation.append({"heading_deg": h, "per_omega": rows})

    out = {
        "format": "knuckle hydrodynamic database 1",
        "source": f"Capytaine {cpt.__version__}, tools/capytaine/box_barge.py "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "body": {"shape": "box", "length_m": L, "beam_m": B, "depth_m": D, "draft_m": T, "kg_m": a.kg},
        "panels": int(hull.nb_faces),
        "water_density_kg_m3": a.rho,
        "gravity_m_s2": a.g,
        "water_depth": "infinite",
        "reference_point_m": [0.0, 0.0, 0.0],
        "dofs": ["surge", "sway", "heave", "roll", "pitch", "yaw"],
        "omega_rad_s": [float(w) for w in omegas],
        "added_mass": added,
        "added_mass_infinite_frequency": added_inf,
        "radiation_damping": damping,
        "hydrostatic_stiffness": [[float(stiffness.sel(influenced_dof=i, radiating_dof=j)) for j in DOFS] for i in DOFS],
        "excitation": excitation,
    }
    with open(a.out, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    return ds


if __name__ == "__main__":
    main()
