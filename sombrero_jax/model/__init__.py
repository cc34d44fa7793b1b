"""Physics of the SEP solar-Oberth mission: constants, launch, dynamics, flyby, coast."""
