"""One-off numerical questions (``fvk investigate NAME``; docs: investigations/): each module answers one, from
committed data or from short runs, and prints what its page quotes.  They use only fvk's public functions, and no
product command reads their outputs."""
