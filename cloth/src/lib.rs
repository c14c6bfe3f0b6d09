//! Verlet cloth on the GPU (lands with the cloth issue).
