"""Pure numpy plant models of the ACRV capsule: gravity, atmosphere, aerodynamics, RCS, rigid body."""
