"""``/patients/{pid}/rom/proposals``: what a ROM assessment proposes, stored, not applied, until
the clinician confirms it (``POST …/{id}/confirm`` saves it as the patient's next ROM version of
its kind: passive, the range that bounds motion, or active).

A proposal is made from the ranges reached per joint (posted) or from a session of the patient
on that robot, whose motion-phase samples are the assessment (:mod:`app.interaction.assessment`:
a joint that moved less than 2° keeps its range, a bound within 1° of the range the arm ran in
is flagged ``at_wall``, nothing beyond the device limits). The range it ran in is the patient's
current passive ROM (else the device's).
"""

from __future__ import annotations

from fastapi import APIRouter, Request

from app.api.context import Db, audit
from app.api.responses import json_response
from app.api.schemas.common import PathId
from app.api.schemas.rom import RomOut, RomProposalIn, RomProposalOut
from app.api.security import ClinicianWriter, Reader
from app.exceptions import InvalidInput
from app.interaction.assessment import proposal_from_reached, reached_range
from app.prescribing import rom_document, rom_profile
from app.prescribing.robots import fitted_robot, robot_by_id
from app.storage import patients as patient_store
from app.storage import prescriptions as prescription_store
from app.storage import rom_proposals as store
from app.storage import samples as sample_store
from app.storage import sessions as session_store
from app.storage import write_transaction
from app.trajectory import RomProfile

router = APIRouter(prefix="/patients/{pid}/rom/proposals", tags=["rom"])
PatientId = PathId("patient")
ProposalId = PathId("ROM proposal")


@router.post("", status_code=201, response_model=RomProposalOut,
             summary="Propose a ROM version from an assessment (stored, not applied)")
async def propose(pid: PatientId, body: RomProposalIn, request: Request, db: Db,
                  principal: ClinicianWriter):
    patient = patient_store.require_patient(db, pid)
    robot = fitted_robot(robot_by_id(body.robot).id, patient_store.segments_m(patient))
    if (body.reached is None) == (body.session_id is None):
        raise InvalidInput("reached/session_id", None, "exactly one of reached (ranges per "
                           "joint) and session_id")
    rom_row = patient_store.current_rom(db, pid, robot.id)
    rom = RomProfile.for_robot(robot) if rom_row is None else rom_profile(robot, rom_row)
    if body.reached is not None:
        reached = {j: (r.min_deg, r.max_deg) for j, r in body.reached.items()}
    else:
        reached = _session_reached(db, pid, body.session_id, robot)
    proposal = proposal_from_reached(reached, robot, rom, kind=body.kind)
    with write_transaction(db):
        saved = store.create_proposal(
            db, pid, robot=robot.id, kind=body.kind,
            source="reached" if body.session_id is None else "session",
            session_id=body.session_id, document=proposal["rom"],
            reached=proposal["joints"], created_by=principal.label)
        audit(request, db, principal, "rom.propose", patient_id=pid, after=saved)
    return json_response(_document(saved), 201)


@router.get("", summary="The patient's ROM proposals, newest first")
async def list_proposals(pid: PatientId, db: Db, principal: Reader):
    return json_response({"proposals": [_document(p) for p in store.list_proposals(db, pid)]})


@router.get("/{proposal_id}", response_model=RomProposalOut, summary="One ROM proposal")
async def get_proposal(pid: PatientId, proposal_id: ProposalId, db: Db, principal: Reader):
    return json_response(_document(store.get_proposal(db, pid, proposal_id)))


@router.post("/{proposal_id}/confirm", response_model=RomOut,
             summary="Confirm a proposal: it becomes the patient's next ROM version of its kind",
             responses={409: {"description": "the proposal was confirmed already"}})
async def confirm(pid: PatientId, proposal_id: ProposalId, request: Request, db: Db,
                  principal: ClinicianWriter):
    with write_transaction(db):
        before = store.get_proposal(db, pid, proposal_id)
        proposal, saved = store.confirm_proposal(db, pid, proposal_id,
                                                 confirmed_by=principal.label)
        audit(request, db, principal, "rom.confirm", patient_id=pid, before=before,
              after=saved)
    return json_response(rom_document(saved))


def _session_reached(db, pid: int, sid: int, robot) -> dict:
    """The ranges reached in session ``sid``'s motion phase (a session of the patient on
    ``robot``)."""
    session = session_store.require_session(db, sid)
    if session["patient_id"] != pid:
        raise InvalidInput("session_id", sid, f"a session of patient {pid}")
    ran_on = prescription_store.require_prescription(db, session["prescription_id"])["robot"]
    if ran_on != robot.id:
        raise InvalidInput("session_id", sid, f"a session on {robot.id} (it ran on {ran_on})")
    block = sample_store.read_samples(db, sid, robot.dof)
    try:
        return reached_range(block, robot)
    except InvalidInput:
        raise InvalidInput("session_id", sid, "a session with recorded motion samples"
                           ) from None


def _document(row: dict) -> dict:
    return {"id": row["id"], "patient_id": row["patient_id"], "robot": row["robot"],
            "kind": row["kind"], "source": row["source"], "session_id": row["session_id"],
            "rom": row["document"], "joints": row["reached"],
            "status": "proposed" if row["rom_profile_id"] is None else "confirmed",
            "rom_version_id": row["rom_profile_id"], "created_by": row["created_by"],
            "created_at": row["created_at"], "confirmed_by": row["confirmed_by"],
            "confirmed_at": row["confirmed_at"]}
