"""Cases for an implementation of the observer (OA). None yet: the kit's scripted gesturer
and operator for this role are still to be written (docs/conformance.md, "Not done yet")."""
