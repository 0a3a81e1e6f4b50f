//! Coupling hard cases (see the module list in main.rs).
