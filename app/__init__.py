"""CVFST web service: FastAPI application, job storage and the service layer around ``solver``."""
