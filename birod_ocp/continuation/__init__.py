"""Continuation kernels, independent of the physics and of the problem layer: how a point at a
parameter value is solved (path.py), the step control and state (control.py), the steppers
behind one interface (stepper.py, registry.py: natural.py, pseudo.py on the arclength system of
arclength.py), event location and tests (locate.py, crossings.py, guard.py) and their sparse
linear algebra (linalg.py). The sweep driver (sweep/) and the homotopy (strategy/) walk with them.
"""
