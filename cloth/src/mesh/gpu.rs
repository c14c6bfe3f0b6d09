pub struct MeshGpuSolver;
