"""``GET /api/v1/viewer/scene``: where the dashboard's iframe finds the 3D view of a
prescription (preview) or a session (live, replay), with the ticket the viewer asks for.

A plain router, always served: when the console runs without its 3D view (``start_viewer``
off, or the viewer failed to start) the route answers 503 with a body that says so, and the
dashboard shows that the 3D view is off. The viewer itself (``app.viewer``) is started by the
app's lifespan and found in ``app.state.viewer``; it imports nothing of the API.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request
from pydantic import BaseModel, Field

from app.api.context import Db
from app.api.responses import json_response
from app.api.schemas.common import MAX_ID
from app.api.security import Reader
from app.storage import prescriptions as prescription_store
from app.storage import sessions as session_store

VIEWER_OFF = "the 3D view is off on this console (it was started without it)"
router = APIRouter(prefix="/viewer", tags=["viewer"])


class ViewerSceneOut(BaseModel):
    mode: Literal["preview", "live", "replay"]
    id: int
    port: int = Field(description="the viewer's port on the console's host")
    path: str = Field(description="the websocket path to give the viewer: "
                                  "http://HOST:PORT/?websocket=ws://HOST:PORT{path}")


@router.get("/scene", response_model=ViewerSceneOut,
            summary="The 3D view of a prescription (preview) or a session (live, replay)",
            responses={503: {"description": "the console runs without its 3D view"}})
async def viewer_scene(request: Request, db: Db, principal: Reader,
                       mode: Annotated[Literal["preview", "live", "replay"], Query()],
                       id: Annotated[int, Query(ge=1, le=MAX_ID, description=(
                           "prescription id for preview, session id otherwise"))]):
    if mode == "preview":
        prescription_store.require_prescription(db, id)
    else:
        session_store.require_session(db, id)
    viewer = request.app.state.viewer
    if viewer is None:
        raise HTTPException(503, VIEWER_OFF)
    return json_response({"mode": mode, "id": id, "port": viewer.port,
                          "path": viewer.scene_path(mode, id)})
