"""Flight-distance geometry: straight lines, the paper's fast detour model, exact paths around circles."""
