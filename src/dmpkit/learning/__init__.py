"""Learning layer: function approximators for the forcing term."""
