"""Every post-game questionnaire item and scale the study uses: a pure catalogue, no I/O.

The web form (`questionnaire serve`), the paper-form template and the `report` command all read this,
so an item id means the same thing everywhere. Answers are stored raw (1..points); keying is applied
only when scoring.

Scales (docs/questionnaires.md; response formats from the seed, "measures"):
- the seed's own RPU (tp TP1–4, tu TU1–4), RIM (ri RI1–7, rm RM1–4) and AIL (AIL1–4), texts exactly as
  in the seed's table, 6-point Likert;
- Networked Minds (Harms & Biocca 2004): CP1–CP6 = source items 1–6, PMU1–PMU6 = source items 13–18,
  "(my partner)" read as "the robot"; the source is 7-point, the seed answered it on 6;
- IOS (Aron, Aron & Smollan 1992): one 7-step pictorial item;
- RoSAS (Carpinella et al. 2017): 18 attribute words, RW1–6 warmth, RC1–6 competence, RD1–6 discomfort,
  9-point (as the seed);
- Almere Perceived Adaptability (Heerink et al. 2010) in the adaptation by GAIPS / INESC-ID (the seed
  authors' lab) for EMOTE, "Nao/Emys" read as "the robot": PA1–PA3, 6-point (as the seed). Heerink's
  own English wording was not available to check.

Composite scales are the mean of ALL their items, not the mean of the sub-dimension means (the seed
does not say; docs/questionnaires.md): RPU = mean of 8 items, RIM = mean of 11, NM = mean of 12.

Reverse-keyed items (`reverse=True`, scored as points + 1 − answer), docs/questionnaires.md, Keying:
- PMU5 ("Understanding the robot was difficult") and PMU6 ("The robot had difficulty understanding
  me"): negatively worded and reverse-keyed in the source.
- RD1–RD6 (RoSAS discomfort): the seed's "inverting the scores in negative scales". Its text calls RD
  "positive" in every group and the players' feeling about the robot positive; both only hold if RD was
  inverted, so the RD score reads "higher = less discomfort". Inverting flips the sign of group
  differences, not their p-values.
Not reversed:
- RI1, RI3 ("I wouldn't have … without the robot"): negations, but agreeing means the robot was
  essential, which is what RI measures; reversing them would cancel the construct.
- TU1, TU2, TU4 (relying on the screen): ambiguous. Reading A (default): using the screen is the
  designed interaction, so forward-keyed. Reading B (needing the screen = less intuitive) reverses
  them; `TU_READING_B` names them for a report that offers that reading as an option.
- Everything else is worded in the direction of its construct.

Portuguese (European, as the study): every Portuguese text here is the project's own translation
(`TRANSLATION_NOTE`), not a validated one; the seed's Portuguese wording is not published.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

LANGUAGES = ("en", "pt")

TRANSLATION_NOTE: Mapping[str, str] = MappingProxyType(
    {
        "en": "English texts: the seed paper's own items as published; the other scales from their"
        " published sources, with the partner or robot named 'the robot'.",
        "pt": "Tradução para português europeu feita por este projeto (não é uma tradução validada"
        " das escalas originais).",
    }
)

SOURCES: Mapping[str, str] = MappingProxyType(
    {
        "RibeiroPaiva": "Ribeiro, T. & Paiva, A. Avant-Satie! Using ERIK to encode task-relevant expressivity"
        " into the animation of autonomous social robots. INESC-ID & IST, University of Lisbon (the seed"
        " paper), table 'RPU, RIM and AIL questionnaires'.",
        "HarmsBiocca2004": "Harms, C. & Biocca, F. (2004). Internal consistency and reliability of the"
        " Networked Minds measure of social presence. Proc. 7th Int. Workshop on Presence (Presence 2004),"
        " Valencia, pp. 246-251.",
        "Aron1992": "Aron, A., Aron, E. N. & Smollan, D. (1992). Inclusion of Other in the Self Scale and the"
        " structure of interpersonal closeness. J. Personality and Social Psychology 63(4), 596-612,"
        " doi:10.1037/0022-3514.63.4.596.",
        "Carpinella2017": "Carpinella, C. M., Wyman, A. B., Perez, M. A. & Stroessner, S. J. (2017). The"
        " Robotic Social Attributes Scale (RoSAS): Development and Validation. HRI '17, pp. 254-262,"
        " doi:10.1145/2909824.3020208.",
        "Heerink2010": "Heerink, M., Kröse, B., Evers, V. & Wielinga, B. (2010). Assessing Acceptance of"
        " Assistive Social Agent Technology by Older Adults: the Almere Model. Int. J. Social Robotics"
        " 2(4), 361-375, doi:10.1007/s12369-010-0068-5; items as adapted by GAIPS / INESC-ID for the"
        " EMOTE project (gaips.inesc-id.pt/emote/almere).",
    }
)


@dataclass(frozen=True, slots=True)
class Scale:
    """A scored measure: the (keyed) mean of `item_ids`, each answered on 1..points."""

    id: str
    name: str
    points: int
    item_ids: tuple[str, ...]

    @property
    def midpoint(self) -> float:
        """(k + 1) / 2: the seed's neutral point for the one-sample polarity test."""
        return (self.points + 1) / 2


@dataclass(frozen=True, slots=True)
class Item:
    """One question; `text` has one entry per language in `LANGUAGES`."""

    id: str
    points: int
    reverse: bool
    text: Mapping[str, str] = field(hash=False)
    source: str

    def keyed(self, answer: int) -> int:
        """The answer as scored: points + 1 − answer for a reverse-keyed item."""
        return self.points + 1 - answer if self.reverse else answer


def _item(item_id: str, points: int, source: str, en: str, pt: str, reverse: bool = False) -> Item:
    return Item(item_id, points, reverse, MappingProxyType({"en": en, "pt": pt}), source)


_SEED, _NM, _IOS, _ROSAS, _ALMERE = (
    "RibeiroPaiva",
    "HarmsBiocca2004",
    "Aron1992",
    "Carpinella2017",
    "Heerink2010",
)

_RPU = (
    (
        "TP1",
        "The robot knew where each note of each music was.",
        "O robô sabia onde estava cada nota de cada música.",
    ),
    (
        "TP2",
        "The robot always understood what note I had played.",
        "O robô percebeu sempre que nota eu tinha tocado.",
    ),
    ("TP3", "The robot knew each music very well.", "O robô conhecia muito bem cada música."),
    ("TP4", "The robot knew every music by heart.", "O robô sabia todas as músicas de cor."),
    (
        "TU1",
        "I had to look at the screen to know what happened at each moment.",
        "Tive de olhar para o ecrã para saber o que acontecia em cada momento.",
    ),
    (
        "TU2",
        "I wouldn't understand the game without looking at the screen.",
        "Não teria percebido o jogo sem olhar para o ecrã.",
    ),
    (
        "TU3",
        "The game screen had all the info I needed to understand the game.",
        "O ecrã do jogo tinha toda a informação de que eu precisava para perceber o jogo.",
    ),
    (
        "TU4",
        "I had to follow the screen to know what to do.",
        "Tive de seguir o ecrã para saber o que fazer.",
    ),
)
_RIM = (
    (
        "RI1",
        "I wouldn't have understood the game without the robot.",
        "Não teria percebido o jogo sem o robô.",
    ),
    (
        "RI2",
        "I managed to find the correct notes thanks to the robot.",
        "Consegui encontrar as notas certas graças ao robô.",
    ),
    (
        "RI3",
        "I wouldn't have discovered the musics without the robot's help.",
        "Não teria descoberto as músicas sem a ajuda do robô.",
    ),
    (
        "RI4",
        "The tips that the robot gave me helped me to find the correct notes.",
        "As dicas que o robô me deu ajudaram-me a encontrar as notas certas.",
    ),
    (
        "RI5",
        "The robot's tips were consistent with my attempts to find each correct note.",
        "As dicas do robô eram coerentes com as minhas tentativas de encontrar cada nota certa.",
    ),
    (
        "RI6",
        "The robot gave me tips while I was trying to find each correct note.",
        "O robô dava-me dicas enquanto eu tentava encontrar cada nota certa.",
    ),
    (
        "RI7",
        "I was able to understand if I was close or far from the correct note thanks to the robot's tips.",
        "Graças às dicas do robô, consegui perceber se estava perto ou longe da nota certa.",
    ),
    (
        "RM1",
        "The robot wanted me to find the correct notes.",
        "O robô queria que eu encontrasse as notas certas.",
    ),
    (
        "RM2",
        "The robot wanted me to discover all of the musics.",
        "O robô queria que eu descobrisse todas as músicas.",
    ),
    (
        "RM3",
        "The robot was enthusiastic with my attempts to find the correct notes.",
        "O robô mostrava-se entusiasmado com as minhas tentativas de encontrar as notas certas.",
    ),
    ("RM4", "The robot thought about helping me.", "O robô pensava em ajudar-me."),
)
_AIL = (
    ("AIL1", "The robot's movement was smooth and natural.", "O movimento do robô era suave e natural."),
    ("AIL2", "The robot seemed to be alive.", "O robô parecia estar vivo."),
    (
        "AIL3",
        "The robot reminded me of characters I know from movies.",
        "O robô fez-me lembrar personagens que conheço dos filmes.",
    ),
    ("AIL4", "The robot's motion followed my rhythm.", "O movimento do robô acompanhava o meu ritmo."),
)
# Harms & Biocca 2004, Table 3, items 1-6 (co-presence) and 13-18 (perceived message understanding).
_CP = (
    ("CP1", "I noticed the robot.", "Reparei no robô."),
    ("CP2", "The robot noticed me.", "O robô reparou em mim."),
    ("CP3", "The robot's presence was obvious to me.", "A presença do robô era evidente para mim."),
    ("CP4", "My presence was obvious to the robot.", "A minha presença era evidente para o robô."),
    ("CP5", "The robot caught my attention.", "O robô captou a minha atenção."),
    ("CP6", "I caught the robot's attention.", "Eu captei a atenção do robô."),
)
_PMU = (
    ("PMU1", "My thoughts were clear to the robot.", "Os meus pensamentos eram claros para o robô."),
    ("PMU2", "The robot's thoughts were clear to me.", "Os pensamentos do robô eram claros para mim."),
    ("PMU3", "It was easy to understand the robot.", "Foi fácil perceber o robô."),
    ("PMU4", "The robot found it easy to understand me.", "O robô achou fácil perceber-me."),
    ("PMU5", "Understanding the robot was difficult.", "Perceber o robô foi difícil."),
    ("PMU6", "The robot had difficulty understanding me.", "O robô teve dificuldade em perceber-me."),
)
_PMU_REVERSED = frozenset({"PMU5", "PMU6"})
# RoSAS: attribute words, rated for how closely each is associated with the robot.
_RW = (
    ("RW1", "Feeling", "Com sentimentos"),
    ("RW2", "Happy", "Feliz"),
    ("RW3", "Organic", "Orgânico"),
    ("RW4", "Compassionate", "Compassivo"),
    ("RW5", "Social", "Social"),
    ("RW6", "Emotional", "Emotivo"),
)
_RC = (
    ("RC1", "Capable", "Capaz"),
    ("RC2", "Responsive", "Reativo"),
    ("RC3", "Interactive", "Interativo"),
    ("RC4", "Reliable", "Fiável"),
    ("RC5", "Competent", "Competente"),
    ("RC6", "Knowledgeable", "Conhecedor"),
)
_RD = (
    ("RD1", "Scary", "Assustador"),
    ("RD2", "Strange", "Estranho"),
    ("RD3", "Awkward", "Desajeitado"),
    ("RD4", "Dangerous", "Perigoso"),
    ("RD5", "Awful", "Horrível"),
    ("RD6", "Aggressive", "Agressivo"),
)
_PA = (
    (
        "PA1",
        "I think the robot can change itself to what I need.",
        "Acho que o robô se consegue adaptar àquilo de que preciso.",
    ),
    (
        "PA2",
        "I think the robot will only do what I need at that particular moment.",
        "Acho que o robô só fará aquilo de que preciso naquele momento em particular.",
    ),
    (
        "PA3",
        "I think the robot will help me when I consider it to be necessary.",
        "Acho que o robô me ajudará quando eu considerar que é necessário.",
    ),
)
IOS_TEXT: Mapping[str, str] = MappingProxyType(
    {
        "en": "Which picture best describes your relationship with the robot during the game?",
        "pt": "Qual das imagens descreve melhor a sua relação com o robô durante o jogo?",
    }
)

ITEMS: tuple[Item, ...] = (
    *(_item(i, 6, _SEED, en, pt) for i, en, pt in _RPU + _RIM + _AIL),
    *(_item(i, 6, _NM, en, pt, reverse=i in _PMU_REVERSED) for i, en, pt in _PMU + _CP),
    _item("IOS", 7, _IOS, IOS_TEXT["en"], IOS_TEXT["pt"]),
    *(_item(i, 9, _ROSAS, en, pt) for i, en, pt in _RW + _RC),
    *(_item(i, 9, _ROSAS, en, pt, reverse=True) for i, en, pt in _RD),
    *(_item(i, 6, _ALMERE, en, pt) for i, en, pt in _PA),
)


def _ids(*groups: tuple[tuple[str, str, str], ...]) -> tuple[str, ...]:
    return tuple(row[0] for group in groups for row in group)


SCALES: tuple[Scale, ...] = (
    Scale("RPU", "Robot's Performance & Task Usability (mean of all 8 items)", 6, _ids(_RPU)),
    Scale("tp", "Task Performance", 6, _ids(_RPU[:4])),
    Scale("tu", "Task Usability", 6, _ids(_RPU[4:])),
    Scale("RIM", "Robot's Intention & Motivation (mean of all 11 items)", 6, _ids(_RIM)),
    Scale("ri", "Robot's Intention", 6, _ids(_RIM[:7])),
    Scale("rm", "Robot's Motivation", 6, _ids(_RIM[7:])),
    Scale("AIL", "Animation Illusion of Life", 6, _ids(_AIL)),
    Scale("NM", "Networked Minds social presence, PMU + CP (mean of all 12 items)", 6, _ids(_PMU, _CP)),
    Scale("PMU", "Networked Minds: Perceived Message Understanding", 6, _ids(_PMU)),
    Scale("CP", "Networked Minds: Co-Presence", 6, _ids(_CP)),
    Scale("IOS", "Inclusion of Other in the Self (pictorial)", 7, ("IOS",)),
    Scale("RC", "RoSAS Competence", 9, _ids(_RC)),
    Scale("RW", "RoSAS Warmth", 9, _ids(_RW)),
    Scale("RD", "RoSAS Discomfort, inverted (higher = less discomfort)", 9, _ids(_RD)),
    Scale("PA", "Almere Perceived Adaptability", 6, _ids(_PA)),
)

TU_READING_B: frozenset[str] = frozenset({"TU1", "TU2", "TU4"})
"""The TU items a report would reverse under reading B (module docstring); not reversed by default."""

_BY_ID: Mapping[str, Item] = MappingProxyType({item.id: item for item in ITEMS})


def item_by_id(item_id: str) -> Item:
    """The item with this id; KeyError for an unknown id."""
    return _BY_ID[item_id]


def scale_by_id(scale_id: str) -> Scale:
    """The scale with this id; KeyError for an unknown id."""
    for scale in SCALES:
        if scale.id == scale_id:
            return scale
    raise KeyError(scale_id)
