"""One APIRouter per resource: scenario submissions, jobs, operations (health, metrics)."""
