"""The lattice SCE solution's fitted (A, B) of the paper's asymptotic form beside the paper's series, per cutoff and g
(docs/methods/overview.md): ``fvk paper sce`` (seconds), the table of :func:`fvk.theory.tables.table`."""


def run(a) -> int:
    from fvk.theory.tables import table

    print(table())
    return 0
