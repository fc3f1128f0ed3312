"""Output writers: one module per file format behind one interface (base.Writer), listed in
registry.py. `birod solve`, `birod sweep` and `birod atlas` pick their writers there."""
