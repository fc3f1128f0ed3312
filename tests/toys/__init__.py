"""Toy plug-ins a contributor would write (one module each), registered by the tests that use them."""
