"""``python -m fvk.theory``: fitted (A, B) beside the paper's series, as a Markdown table."""

from fvk.theory.tables import table

print(table())
