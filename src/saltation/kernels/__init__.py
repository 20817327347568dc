"""The kernel layer: grain-state layout and run state declared once, integrators as stage tables,
the loops of one time step (Eq. 1-5, 9-14) and the code generator that specialises them per scene."""
