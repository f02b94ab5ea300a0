// Implemented by the mesh-loading work (issue 2).
