"""The three-link chain with one stopper at the knee that the chain tests share (thigh 2 kg / 0.4 m, shank
1 kg / 0.4 m, foot 0.3 kg / 0.15 m; the knee stiff, k = 1e12, chi = 0.8), as scene text with the keys a test
varies."""


def knee3(name: str = "knee3", *, free=("chi", "k"), targets=("casadi",), inputs=(),
          outputs=("energy", "angular_momentum"), r: float | None = None, t_end: float | None = None) -> str:
    """The scene file's text; ``r`` and ``t_end`` are written only when given."""
    def names(items):
        return "[" + ", ".join(f'"{item}"' for item in items) + "]"

    top = [f'name = "{name}"', "description = \"three links, one stopper at the knee\"",
           f"targets = {names(targets)}", f"free = {names(free)}", f"outputs = {names(outputs)}"]
    if inputs:
        top.append(f"inputs = {names(inputs)}")
    links = "".join(f'[[geometry.links]]\nname = "{link}"\nmass = {mass}\nlength = {length}\n'
                    for link, mass, length in (("thigh", 2.0, 0.4), ("shank", 1.0, 0.4), ("foot", 0.3, 0.15)))
    knee = '[[stoppers]]\nname = "knee"\njoint = "shank"\nside = "upper"\nk = 1e12\nchi = 0.8\n'
    if r is not None:
        knee += f"r = {r!r}\n"
    initial = "[initial]\nstate = [-1.0, -1.0, 0.5, 0.0, 0.0, 0.0]\n"
    if t_end is not None:
        initial += f"t_end = {t_end!r}\n"
    return "\n".join(top) + "\n" + links + knee + initial
