"""The model (docs/physics.md): a neutrally buoyant ellipsoid, its added mass, and the
Lie-Poisson equations of its steady motions.  The lowest layer: numpy and scipy only.

* ``vehicle``: ``Vehicle``, the description the core works on (SI floats or arrays);
* ``added_mass``, ``elliptic``: Lamb's added mass of an ellipsoid (Carlson's R_D);
* ``mass_properties``: the generalized inertia [[J, D], [D^T, M]] and its inverse blocks;
* ``forces``: SNAME derivatives and fins, F(nu) and dF/dnu; the SNAME order;
* ``dynamics``: the vector field, Hamiltonian and Jacobian, with an optional force term;
* ``integrals``: the Casimirs and symmetry integrals, their gradients and Hessians;
* ``scaling``: the dimensionless coordinates every tolerance is measured in;
* ``equilibria``: the families of steady motions (axial, oblique, state);
* ``refine``: Newton refinement of a given state to an equilibrium.
"""
