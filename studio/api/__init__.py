"""The studio's REST API: thin FastAPI routers over `studio.service.Studio` and the robot link."""

from studio.api.app import create_app

__all__ = ["create_app"]
