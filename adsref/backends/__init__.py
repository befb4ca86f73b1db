"""Execution backends: the numpy reference and drjit (LLVM) kernels behind one interface."""
