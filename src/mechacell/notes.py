"""What a result says beside its numbers, as a record: a :class:`Note` is a code and the
values it was made from, rendered to text only where a person reads it.

Each kind of note is declared once, where it is made, as a :class:`NoteKind`: its code
(unique across mechacell, checked when the kind is declared) and the sentence its values
fill in. Code reads notes by kind (``note.kind is PASSED_OVER``), never by their wording;
``design.json`` carries both the sentences (``notes``) and the records
(``note_records``: ``{"code", "values"}``) so that a script can do the same.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

__all__ = ["Note", "NoteKind", "note_kind", "declared", "texts", "records", "notes_json"]

_KINDS: dict[str, NoteKind] = {}


@dataclass(frozen=True, eq=False)
class NoteKind:
    """One kind of note: ``code`` (``"sizing.passed_over"``), and how its values read:
    ``template`` filled by :meth:`str.format`, or ``render`` (values → text) where a
    sentence needs more than that (a list joined, a clause that only some values add)."""

    code: str
    template: str = ""
    render: Callable[[Mapping[str, object]], str] | None = None

    def __call__(self, **values) -> Note:
        return Note(self, values)

    def text(self, values: Mapping[str, object]) -> str:
        return self.render(values) if self.render is not None else self.template.format(
            **values)


def note_kind(code: str, template: str = "", render=None) -> NoteKind:
    """Declare a kind of note; a code already declared is refused (two kinds would be
    told apart by nothing)."""
    if code in _KINDS:
        raise ValueError(f"note code {code!r} is declared twice")
    if not template and render is None:
        raise ValueError(f"note code {code!r} needs a template or a render function")
    kind = _KINDS[code] = NoteKind(code, template, render)
    return kind


def declared(code: str) -> NoteKind | None:
    """The kind declared with ``code``, or None."""
    return _KINDS.get(code)


@dataclass(frozen=True)
class Note:
    """A note of ``kind`` made from ``values`` (numbers, names, lists of them)."""

    kind: NoteKind
    values: Mapping[str, object] = field(default_factory=dict)

    @property
    def code(self) -> str:
        return self.kind.code

    @property
    def text(self) -> str:
        return self.kind.text(self.values)

    def __str__(self) -> str:
        return self.text

    def as_dict(self) -> dict:
        return {"code": self.code, "values": dict(self.values)}


def texts(notes: Iterable[Note]) -> list[str]:
    """The notes as sentences, in order."""
    return [n.text for n in notes]


def records(notes: Iterable[Note]) -> list[dict]:
    """The notes as ``{"code", "values"}`` records, in order."""
    return [n.as_dict() for n in notes]


def notes_json(notes) -> dict:
    """A result's JSON keys for its notes: ``notes`` (the sentences) and
    ``note_records`` (the records)."""
    notes = list(notes)
    return {"notes": texts(notes), "note_records": records(notes)}
