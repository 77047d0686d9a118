"""Back-end configurations: one frozen dataclass per back end, whose fields are template variables.

Templates test these booleans and place these strings; they never compare back-end names.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import Enum


class CType(Enum):
    """The scalar type of a C build (scene key ``c_types``)."""

    DOUBLE = "double"
    FLOAT = "float"


@dataclass(frozen=True)
class CBackend:
    """One C build of a scene.

    scalar: the C type of every argument, output and temporary (double | float).
    suffix: appended to the scene identifier in file, function and macro names ("" | "_f32").
    literal_suffix: after every floating-point literal ("" | "f": a float literal, not a double one).
    math_suffix: after every <math.h> function name ("" | "f": sinf, cosf, tanhf, sqrtf, powf ...).
    cplusplus: wrap the header's declarations in extern "C" when included from C++.
    """

    scalar: str
    suffix: str
    literal_suffix: str
    math_suffix: str
    cplusplus: bool = True

    @classmethod
    def of(cls, ctype: CType) -> CBackend:
        if ctype is CType.DOUBLE:
            return cls(scalar="double", suffix="", literal_suffix="", math_suffix="")
        return cls(scalar="float", suffix="_f32", literal_suffix="f", math_suffix="f")

    @property
    def single(self) -> bool:
        """True for the float build (constants are rounded to float before printing)."""
        return self.scalar == "float"

    def prefix(self, ident: str) -> str:
        """C name prefix and file stem: <ident> or <ident>_f32."""
        return f"{ident}{self.suffix}"

    def variables(self) -> dict:
        """The template variables of this build."""
        return asdict(self)


@dataclass(frozen=True)
class CasadiBackend:
    """The CasADi module. symbolic: the CasADi symbol class the Functions are built from (SX: scalar
    expression graphs, the fast choice for these small dense functions)."""

    symbolic: str = "SX"

    def variables(self) -> dict:
        return asdict(self)


CASADI = CasadiBackend()
DOUBLE = CBackend.of(CType.DOUBLE)
FLOAT = CBackend.of(CType.FLOAT)
