"""Two-level voltage-source inverter models: space-vector modulation, switched model."""
