"""hexaglide_drivers package."""
