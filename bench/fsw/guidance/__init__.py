"""Fine ADCS guidance: pointing targets, slews, sun exclusion."""
