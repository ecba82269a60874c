"""Checks a committed hydrodynamic database against a fresh Capytaine run, and writes
Capytaine's own motion RAOs for the matrices knuckle gives it (tests/capytaine.rs).

    python tools/capytaine/check.py --database vessels/lab-barge.hydro.json \
        --matrices matrices.json --out raos.json -- BOX_BARGE_ARGUMENTS...

It re-runs tools/capytaine/box_barge.py with the arguments after `--` into a temporary
file and prints, for each of added_mass, added_mass_infinite_frequency,
radiation_damping and the excitation's amplitudes, the largest difference from the
committed database relative to that quantity's largest magnitude (per degree of freedom
pair), then exits 1 if any exceeds 2 %. `--matrices` is a JSON of knuckle's inertia
matrix (6x6), hydrostatic stiffness, dissipation and stiffness beside the radiation
(viscous and mooring); `--out` receives Capytaine's RAO per heading and frequency from
the fresh dataset (cpt.post_pro.rao), conjugated into knuckle's phase convention
(exp(+i omega t)): {"headings_deg", "omega_rad_s", "re", "im"} indexed [heading][omega][dof].
"""

import argparse
import json
import os
import sys
import tempfile

import numpy as np
import xarray as xr
import capytaine as cpt

sys.path.insert(0, os.path.dirname(__file__))
import box_barge  # noqa: E402


def worst(fresh, committed):
    fresh, committed = np.asarray(fresh), np.asarray(committed)
    scale = np.abs(committed).max()
    return float(np.abs(fresh - committed).max() / scale) if scale > 0 else 0.0


def main():
    argv = sys.argv[1:]
    split = argv.index("--")
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--database", required=True)
    p.add_argument("--matrices", required=True)
    p.add_argument("--out", required=True)
    a = p.parse_args(argv[:split])
    barge_args = argv[split + 1 :]
    with open(a.database) as f:
        committed = json.load(f)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "fresh.json")
        ds = box_barge.compute(barge_args + ["--out", path])
        with open(path) as f:
            fresh = json.load(f)
    failed = False
    for field in ["added_mass", "radiation_damping"]:
        for i in range(6):
            for j in range(6):
                d = worst(np.array(fresh[field])[:, i, j], np.array(committed[field])[:, i, j])
                scale = np.abs(np.array(committed[field])[:, i, i]).max() * np.abs(np.array(committed[field])[:, j, j]).max()
                # Off-diagonal entries against the geometric mean of their diagonals.
                if i != j and scale > 0:
                    d = float(np.abs(np.array(fresh[field])[:, i, j] - np.array(committed[field])[:, i, j]).max() / np.sqrt(scale))
                if d > 0.02:
                    print(f"{field}[{i}][{j}]: {d:.3%}")
                    failed = True
    inf_d = worst(fresh["added_mass_infinite_frequency"], committed["added_mass_infinite_frequency"])
    print(f"added_mass_infinite_frequency: {inf_d:.3e}")
    failed |= inf_d > 0.02
    for h_fresh, h_committed in zip(fresh["excitation"], committed["excitation"]):
        for j in range(6):
            f_amp = np.array([r["amplitude"][j] for r in h_fresh["per_omega"]])
            c_amp = np.array([r["amplitude"][j] for r in h_committed["per_omega"]])
            d = worst(f_amp, c_amp)
            if d > 0.02:
                print(f"excitation {h_committed['heading_deg']} deg, dof {j}: {d:.3%}")
                failed = True
    print("database: " + ("differs" if failed else "within 2 %"))

    with open(a.matrices) as f:
        m = json.load(f)
    dofs = box_barge.DOFS
    coords = {"influenced_dof": dofs, "radiating_dof": dofs}
    def matrix(name):
        return xr.DataArray(np.array(m[name]), coords=coords, dims=["influenced_dof", "radiating_dof"])

    ds["inertia_matrix"] = matrix("inertia_matrix")
    ds["hydrostatic_stiffness"] = matrix("hydrostatic_stiffness")
    rao = cpt.post_pro.rao(ds, dissipation=matrix("dissipation"), stiffness=matrix("stiffness"))
    headings = [float(h) for h in np.degrees(rao.wave_direction.values)]
    omegas = [float(w) for w in rao.omega.values]
    re, im = [], []
    for beta in rao.wave_direction.values:
        re.append([[float(np.conj(complex(rao.sel(wave_direction=beta, omega=w, radiating_dof=d))).real) for d in dofs] for w in omegas])
        im.append([[float(np.conj(complex(rao.sel(wave_direction=beta, omega=w, radiating_dof=d))).imag) for d in dofs] for w in omegas])
    with open(a.out, "w") as f:
        json.dump({"headings_deg": headings, "omega_rad_s": omegas, "re": re, "im": im}, f)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
