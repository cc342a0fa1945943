"""The offline models of the paper's §2.1, one module each."""
