"""Service layer: what the routes call.  No HTTP here and no physics."""
