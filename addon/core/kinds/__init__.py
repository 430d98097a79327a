"""Node kinds registered into the catalog, one module per category group."""
