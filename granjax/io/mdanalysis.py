"""Open a granjax H5MD file in MDAnalysis.

granjax writes H5MD in SI units ("m", "m s-1", "s"). MDAnalysis 2.x's H5MD reader translates
only Angstrom, nm, pm and fm as lengths and refuses any other unit, whatever its options. Rather
than drop or fake the unit attributes (every H5MD reader would then take metres for its own
default unit, 1e10 off for MDAnalysis), :func:`universe` registers the metre in MDAnalysis's
unit tables (1 m = 1e10 Angstrom; "m s-1" and "s" it knows) and opens the file; MDAnalysis then
converts to its Angstrom and ps as it does for any H5MD file.
"""


def register_si_units():
    """Teach MDAnalysis's H5MD reader the metre (idempotent; nothing MDAnalysis knew changes)."""
    from MDAnalysis import units
    from MDAnalysis.coordinates.H5MD import H5MDReader

    units.lengthUnit_factor.setdefault("m", 1e-10)  # value in unit per Angstrom
    units.conversion_factor["length"].setdefault("m", 1e-10)
    H5MDReader._unit_translation["length"].setdefault("m", "m")
    return units


def universe(path):
    """An MDAnalysis Universe over the snapshots of ``path`` (positions in Angstrom, times in ps,
    as MDAnalysis converts them). MDAnalysis reads one particle group: the first member of an
    ensemble ("all" or "member_000")."""
    import h5py
    import MDAnalysis

    register_si_units()
    with h5py.File(path, "r") as f:
        first = sorted(f["particles"])[0]
        number = f[f"particles/{first}/position/value"].shape[1]
    u = MDAnalysis.Universe.empty(number, trajectory=True)
    u.load_new(str(path), format="H5MD")
    return u


__all__ = ["register_si_units", "universe"]
