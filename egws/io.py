r"""Contact files: read and write ``{"contacts": [{"position", "normal", "friction", "max_force"}, ...]}`` (JSON).

A contact file holds one JSON object whose ``"contacts"`` is a list of contacts, each with its position [m] and
inward unit normal in the object's frame, its friction coefficient and its largest normal force [N] (the paper's
:math:`f_{c,\max}`), optionally the finger ``link`` that makes it and a ``tangent`` reference direction. This is
what ``egws quality --contacts`` reads and what :func:`write_contacts` writes.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .contacts import Contact
from .exceptions import InvalidContact, InvalidInput

#: The shipped example: a three-finger pinch on the paper's 1200-facet box (``egws demo``).
DEMO_CONTACTS = Path(__file__).parent / "data" / "demo" / "box_pinch_contacts.json"


def read_contacts(path: str | Path) -> list[Contact]:
    """Read a contacts file ``{"contacts": [{"position", "normal", "friction", "max_force"}, ...]}``.

    Parameters
    ----------
    path
        The JSON file.

    Returns
    -------
    list of Contact
        The contacts, in the file's order.

    Raises
    ------
    InvalidInput
        The file is missing, unreadable or not JSON.
    InvalidContact
        The JSON does not describe valid contacts (the message names the file and the contact's index).
    """
    file = Path(path)
    try:
        data = json.loads(file.read_text())
    except FileNotFoundError as exn:
        raise InvalidInput(f"contacts file not found: {file}") from exn
    except (OSError, UnicodeDecodeError) as exn:
        raise InvalidInput(f"cannot read contacts file {file}: {exn}") from exn
    except json.JSONDecodeError as exn:
        raise InvalidInput(f"contacts file {file} is not valid JSON: {exn.msg} at line {exn.lineno}") from exn
    return contacts_from_dict(data, source=str(file))


def contacts_from_dict(data: Any, source: str = "contacts") -> list[Contact]:
    """Contacts from the parsed JSON of a contacts file.

    Parameters
    ----------
    data
        The parsed object, ``{"contacts": [...]}``.
    source
        Where it came from, the prefix of every error message (a file name).

    Raises
    ------
    InvalidContact
        ``data`` is not such an object, or one of its contacts is invalid.
    """
    if not isinstance(data, dict) or "contacts" not in data:
        what = f"an object with keys {sorted(data)}" if isinstance(data, dict) else type(data).__name__
        raise InvalidContact(f'{source}: expected an object {{"contacts": [...]}}, got {what}')
    if not isinstance(data["contacts"], list):
        raise InvalidContact(
            f'{source}: expected an object {{"contacts": [...]}} whose "contacts" is a list, '
            f"got {type(data['contacts']).__name__}"
        )
    contacts = []
    for k, item in enumerate(data["contacts"]):
        try:
            contacts.append(Contact.from_dict(item))
        except InvalidContact as exn:
            raise InvalidContact(f"{source}: contact {k}: {exn}") from exn
    return contacts


def write_contacts(path: str | Path, contacts: Iterable[Contact]) -> Path:
    """Write contacts to a JSON file that :func:`read_contacts` reads back to equal contacts.

    Parameters
    ----------
    path
        The file to write (its directory must exist).
    contacts
        The contacts; each is written with :meth:`egws.Contact.to_dict` (position [m], normal, friction,
        max_force [N], and link / tangent where set).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InvalidInput
        The file cannot be written.
    """
    file = Path(path)
    text = json.dumps({"contacts": [c.to_dict() for c in contacts]}, indent=2)
    try:
        file.write_text(text + "\n")
    except OSError as exn:
        raise InvalidInput(f"cannot write contacts file {file}: {exn}") from exn
    return file
