"""The questionnaire's HTML pages, rendered from the catalogue: pure functions of their inputs.

One self-contained page: inline CSS, the IOS pictures as inline SVG, no script, no font or image
from anywhere. Answers are native radio buttons inside large labels, so a tap anywhere on an option
selects it, Tab moves between questions and the arrow keys between options. Questions are numbered
by position and never show their item id, which would reveal the dimensions the shuffle masks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from html import escape

from avantsatie.questionnaire.items import SOURCES, TRANSLATION_NOTE, Item
from avantsatie.questionnaire.order import Block, Section

HTML_LANG = {"en": "en", "pt": "pt-PT"}

TEXTS: Mapping[str, Mapping[str, str]] = {
    "en": {
        "title": "Questionnaire about the game with the robot",
        "intro": "Thank you for playing. Please answer every question about the game you have just played"
        " with the robot. There are no right or wrong answers; answer with your first impression.",
        "part": "Part {n} of {total}",
        "agree": "How much do you agree with each sentence?",
        "attributes": "Using the scale provided, how closely are the following attributes associated with"
        " the robot?",
        "picture": "Choose the picture that best describes your relationship with the robot during the game.",
        "question": "Question {n}",
        "submit": "Submit answers",
        "missing": "Please answer these questions before submitting:",
        "invalid": "These answers are not on their scale; please answer them again:",
        "thanks_title": "Thank you",
        "thanks": "Your answers have been saved. You can hand the tablet back to the researcher.",
        "closed_title": "Already answered",
        "closed": "This questionnaire has already been answered. Only the researcher can reopen it.",
        "forbidden_title": "Access denied",
        "forbidden": "This address needs the access link that the researcher's computer printed.",
        "me": "Me",
        "robot": "Robot",
        "sources": "Sources",
    },
    "pt": {
        "title": "Questionário sobre o jogo com o robô",
        "intro": "Obrigado por ter jogado. Responda, por favor, a todas as perguntas sobre o jogo que acabou"
        " de jogar com o robô. Não há respostas certas nem erradas; responda com a sua primeira impressão.",
        "part": "Parte {n} de {total}",
        "agree": "Até que ponto concorda com cada frase?",
        "attributes": "Usando a escala apresentada, até que ponto associa cada um destes atributos ao robô?",
        "picture": "Escolha a imagem que melhor descreve a sua relação com o robô durante o jogo.",
        "question": "Pergunta {n}",
        "submit": "Enviar respostas",
        "missing": "Responda, por favor, a estas perguntas antes de enviar:",
        "invalid": "Estas respostas não estão na escala; responda-lhes de novo:",
        "thanks_title": "Obrigado",
        "thanks": "As suas respostas foram guardadas. Pode devolver o tablet ao investigador.",
        "closed_title": "Já respondido",
        "closed": "Este questionário já foi respondido. Só o investigador o pode reabrir.",
        "forbidden_title": "Acesso negado",
        "forbidden": "Este endereço precisa da ligação de acesso que o computador do investigador mostrou.",
        "me": "Eu",
        "robot": "Robô",
        "sources": "Fontes",
    },
}

# Anchor of every option, per block and language. The seed gives none; 6-point agreement labels are
# the common ones, RoSAS's endpoints and neutral midpoint follow published implementations of it.
ANCHORS: Mapping[Block, Mapping[str, tuple[str, ...]]] = {
    Block.AGREE: {
        "en": (
            "Strongly disagree",
            "Disagree",
            "Slightly disagree",
            "Slightly agree",
            "Agree",
            "Strongly agree",
        ),
        "pt": (
            "Discordo totalmente",
            "Discordo",
            "Discordo ligeiramente",
            "Concordo ligeiramente",
            "Concordo",
            "Concordo totalmente",
        ),
    },
    Block.ATTRIBUTES: {
        "en": ("Definitely not associated", "", "", "", "Neutral", "", "", "", "Definitely associated"),
        "pt": ("Nada associado", "", "", "", "Neutro", "", "", "", "Totalmente associado"),
    },
}

CSS = """
*{box-sizing:border-box}
html{-webkit-text-size-adjust:100%;text-size-adjust:100%}
body{margin:0;font:18px/1.4 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#111;
background:#f4f4f4}
main{max-width:60rem;margin:0 auto;padding:.75rem}
h1{font-size:1.5rem;margin:.5rem 0}
h2{font-size:1.2rem;margin:1.5rem 0 .25rem}
p,legend,li{overflow-wrap:anywhere}
fieldset{min-width:0;margin:0 0 .75rem;padding:.6rem .75rem .75rem;border:2px solid #ccc;border-radius:.5rem;
background:#fff}
legend{float:left;width:100%;padding:0;margin:0 0 .5rem;font-weight:600}
legend .n{color:#555;font-weight:400;margin-right:.35rem}
.scale{clear:both;display:grid;grid-template-columns:repeat(var(--k),minmax(0,1fr));gap:.3rem}
.opt{position:relative;display:block;cursor:pointer;min-width:0}
.opt input{position:absolute;opacity:0;width:1px;height:1px;margin:0}
.opt span{display:flex;align-items:center;justify-content:center;min-height:2.9rem;border:2px solid #777;
border-radius:.4rem;background:#fff;font-weight:600}
.opt:hover span{background:#e8f0f8}
.opt input:checked+span{background:#1b5e9e;border-color:#1b5e9e;color:#fff}
.opt input:focus-visible+span{outline:3px solid #e69500;outline-offset:2px}
.ends{display:flex;justify-content:space-between;gap:1rem;margin-top:.25rem;font-size:.8rem;color:#444}
.ends span:last-child{text-align:right}
.ends.three{display:grid;grid-template-columns:minmax(0,1fr) auto minmax(0,1fr)}
.ends .mid{text-align:center;white-space:nowrap}
.ios{grid-template-columns:repeat(auto-fit,minmax(6.5rem,1fr))}
.ios .opt span{flex-direction:column;padding:.25rem;font-weight:400}
.ios svg{display:block;width:100%;height:auto}
.missing{border-color:#b00020;border-width:3px}
.problems{border:3px solid #b00020;border-radius:.5rem;background:#fff;padding:.5rem 1rem;margin:1rem 0}
.problems a{color:#b00020}
button{font:inherit;font-size:1.2rem;font-weight:600;min-height:3.2rem;padding:0 2rem;margin:1rem 0 2rem;
border:0;border-radius:.5rem;background:#1b5e9e;color:#fff;cursor:pointer;max-width:100%}
button:focus-visible{outline:3px solid #e69500;outline-offset:2px}
footer{font-size:.75rem;color:#555;border-top:1px solid #ccc;margin-top:2rem;padding-top:.5rem}
footer li{margin:.2rem 0}
"""

# IOS geometry (ours; the published figure was not measured, docs/questionnaires.md "IOS"): pair 1
# touches (centre distance 2r), the distance shrinks linearly to 0.2r at pair 7 (almost complete
# overlap, as the figure is described), and each pair's radius is chosen so that the area the two
# circles cover together is the same in every picture, one of Aron et al.'s design requirements.
# The labels sit outside both circles — "me" above the left one, "robot" below the right one — each in
# its circle's colour (and the robot's circle dashed), so no line runs through a label at any overlap.
IOS_STEPS = 7
_IOS_R1 = 44.0
_IOS_W, _IOS_H = 200.0, 186.0
IOS_LABEL_PX = 22.0
IOS_ME_COLOUR, IOS_ROBOT_COLOUR = "#1b5e9e", "#b34700"


def _union_factor(f: float) -> float:
    """Area covered by two circles of radius 1 whose centres are f apart."""
    return 2 * math.pi - 2 * math.acos(f / 2) + (f / 2) * math.sqrt(4 - f * f)


def ios_circles(step: int) -> tuple[float, float]:
    """(radius, centre distance) of IOS picture `step` (1..7), in SVG units."""
    f = 2.0 - (step - 1) * (1.8 / (IOS_STEPS - 1))
    r = _IOS_R1 * math.sqrt(2 * math.pi / _union_factor(f))
    return r, f * r


def ios_svg(step: int, me: str, robot: str) -> str:
    """One IOS picture: two circles, `me` (left, labelled above) and `robot` (right, labelled below)."""
    r, d = ios_circles(step)
    cy = _IOS_H / 2
    x_me, x_robot = _IOS_W / 2 - d / 2, _IOS_W / 2 + d / 2
    gap = 6.0  # between a label and the circles' outermost line
    y_me = cy - r - gap - 0.25 * IOS_LABEL_PX  # baseline: the glyphs' descent stays above the gap
    y_robot = cy + r + gap + 0.8 * IOS_LABEL_PX  # baseline: the cap height stays below the gap
    return (
        f'<svg viewBox="0 0 {_IOS_W:g} {_IOS_H:g}" aria-hidden="true" focusable="false">'
        f'<circle class="me" cx="{x_me:.1f}" cy="{cy:g}" r="{r:.1f}" fill="none"'
        f' stroke="{IOS_ME_COLOUR}" stroke-width="2.5"/>'
        f'<circle class="robot" cx="{x_robot:.1f}" cy="{cy:g}" r="{r:.1f}" fill="none"'
        f' stroke="{IOS_ROBOT_COLOUR}" stroke-width="2.5" stroke-dasharray="7 4"/>'
        f'<text class="me" x="{x_me:.1f}" y="{y_me:.1f}" text-anchor="middle" font-size="{IOS_LABEL_PX:g}"'
        f' fill="{IOS_ME_COLOUR}">{escape(me)}</text>'
        f'<text class="robot" x="{x_robot:.1f}" y="{y_robot:.1f}" text-anchor="middle"'
        f' font-size="{IOS_LABEL_PX:g}" fill="{IOS_ROBOT_COLOUR}">{escape(robot)}</text>'
        "</svg>"
    )


def _document(lang: str, title: str, body: str) -> str:
    return (
        f'<!doctype html>\n<html lang="{HTML_LANG[lang]}"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{escape(title)}</title><style>{CSS}</style></head>\n"
        f"<body><main>\n{body}\n</main></body></html>\n"
    )


def _options(item: Item, block: Block, lang: str, chosen: int | None) -> str:
    anchors = ANCHORS[block][lang]
    parts = [f'<div class="scale" style="--k:{item.points}">']
    for value in range(1, item.points + 1):
        anchor = anchors[value - 1]
        label = f"{value} — {anchor}" if anchor else str(value)
        checked = " checked" if chosen == value else ""
        parts.append(
            f'<label class="opt"><input type="radio" name="{item.id}" value="{value}"'
            f' aria-label="{escape(label)}"{checked}><span>{value}</span></label>'
        )
    parts.append("</div>")
    if block is Block.ATTRIBUTES:
        # RoSAS's three anchors, the midpoint centred under the middle option (5 of 9 is the row's centre)
        middle = (item.points + 1) // 2
        parts.append(
            f'<div class="ends three"><span>1 {escape(anchors[0])}</span>'
            f'<span class="mid">{middle} {escape(anchors[middle - 1])}</span>'
            f"<span>{item.points} {escape(anchors[-1])}</span></div>"
        )
    else:
        parts.append(
            f'<div class="ends"><span>{escape(anchors[0])}</span><span>{escape(anchors[-1])}</span></div>'
        )
    return "".join(parts)


def _ios_options(item: Item, lang: str, chosen: int | None) -> str:
    texts = TEXTS[lang]
    parts = ['<div class="scale ios">']
    for value in range(1, item.points + 1):
        checked = " checked" if chosen == value else ""
        parts.append(
            f'<label class="opt"><input type="radio" name="{item.id}" value="{value}"'
            f' aria-label="{value}"{checked}><span>{ios_svg(value, texts["me"], texts["robot"])}'
            f"{value}</span></label>"
        )
    parts.append("</div>")
    return "".join(parts)


def _problem_list(
    heading: str, ids: Sequence[str], numbers: Mapping[str, int], items: Mapping[str, Item], lang: str
) -> str:
    texts = TEXTS[lang]
    ordered = sorted(ids, key=lambda i: numbers[i])
    entries = "".join(
        f'<li><a href="#q-{i}">{escape(texts["question"].format(n=numbers[i]))}</a>:'
        f" {escape(items[i].text[lang])}</li>"
        for i in ordered
    )
    return f"<p>{escape(heading)}</p><ul>{entries}</ul>"


def form_page(
    sections: Sequence[Section],
    lang: str,
    action: str,
    answers: Mapping[str, int] | None = None,
    missing: Sequence[str] = (),
    invalid: Sequence[str] = (),
) -> str:
    """The questionnaire form, answers kept and the missing or invalid questions listed and marked."""
    texts = TEXTS[lang]
    answers = answers or {}
    flagged = set(missing) | set(invalid)
    numbers: dict[str, int] = {}
    items: dict[str, Item] = {}
    for section in sections:
        for item in section.items:
            numbers[item.id] = len(numbers) + 1
            items[item.id] = item
    body = [f"<h1>{escape(texts['title'])}</h1>", f"<p>{escape(texts['intro'])}</p>"]
    if flagged:
        body.append('<div class="problems" role="alert" id="problems">')
        if missing:
            body.append(_problem_list(texts["missing"], missing, numbers, items, lang))
        if invalid:
            body.append(_problem_list(texts["invalid"], invalid, numbers, items, lang))
        body.append("</div>")
    body.append(f'<form method="post" action="{escape(action)}">')
    for index, section in enumerate(sections, start=1):
        body.append(f"<section><h2>{escape(texts['part'].format(n=index, total=len(sections)))}</h2>")
        body.append(f"<p>{escape(texts[section.block.value])}</p>")
        for item in section.items:
            mark = " missing" if item.id in flagged else ""
            body.append(
                f'<fieldset id="q-{item.id}" class="q{mark}"><legend>'
                f'<span class="n">{numbers[item.id]}.</span>{escape(item.text[lang])}</legend>'
            )
            chosen = answers.get(item.id)
            if section.block is Block.PICTURE:
                body.append(_ios_options(item, lang, chosen))
            else:
                body.append(_options(item, section.block, lang, chosen))
            body.append("</fieldset>")
        body.append("</section>")
    body.append(f'<button type="submit">{escape(texts["submit"])}</button></form>')
    cited = sorted({item.source for item in items.values()})
    notes = "".join(f"<li>{escape(SOURCES[key])}</li>" for key in cited)
    body.append(
        f"<footer><p>{escape(texts['sources'])}:</p><ul>{notes}</ul><p>{escape(TRANSLATION_NOTE[lang])}</p></footer>"
    )
    return _document(lang, texts["title"], "\n".join(body))


def message_page(lang: str, key: str) -> str:
    """A short page: `thanks`, `closed` or `forbidden`."""
    texts = TEXTS[lang]
    title = texts[f"{key}_title"]
    return _document(lang, title, f"<h1>{escape(title)}</h1><p>{escape(texts[key])}</p>")
