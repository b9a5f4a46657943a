"""hexaglide_hil package."""
