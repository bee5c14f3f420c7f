"""The recognizer phrase list: slot phrases plus a junction cover of each command shape."""

from __future__ import annotations

from collections.abc import Iterable

from poseapp.speech.abnf.nodes import MAX_COVER_WORK, GrammarError, Skeleton


def junction_cover(skeleton: Skeleton) -> list[tuple[str, ...]]:
    """Few full phrases of one command shape that together hold every word pair across its joins.

    Vosk turns the phrase list into a bigram model, so what matters is that each pair
    (last word of one part, first word of the next part) occurs, not every combination:
    the cover has the same bigrams as the full product, with a small fraction of its size.
    """
    k = len(skeleton)
    needed: set[tuple[int, str, str]] = set()
    # remaining[i][a]: pairs (a, b) still needed at join i (a = last word of part i).
    remaining: list[dict[str, int]] = [{} for _ in range(k)]
    for i in range(k - 1):
        lasts = {p[-1] for p in skeleton[i].phrases}
        firsts = {p[0] for p in skeleton[i + 1].phrases}
        needed.update((i, a, b) for a in lasts for b in firsts)
        for a in lasts:
            remaining[i][a] = len(firsts)
    # One phrase per (first word, last word): the others score the same (first one wins).
    choices = [list({(p[0], p[-1]): p for p in reversed(seg.phrases)}.values())[::-1]
               for seg in skeleton]
    for i, segment in enumerate(skeleton):
        order = {p: n for n, p in enumerate(segment.phrases)}
        choices[i].sort(key=order.__getitem__)
    cover: list[tuple[str, ...]] = []

    def gain(i: int, previous: tuple[str, ...] | None, phrase: tuple[str, ...]) -> int:
        score = 0
        if previous is not None and (i - 1, previous[-1], phrase[0]) in needed:
            score += 1_000_000  # joins the previous part with a pair not covered yet
        if i < k - 1:
            score += remaining[i].get(phrase[-1], 0)
        return score

    while needed:
        chosen: list[tuple[str, ...]] = []
        for i in range(k):
            previous = chosen[-1] if chosen else None
            chosen.append(max(choices[i], key=lambda p, i=i, prev=previous: gain(i, prev, p)))
        for i in range(k - 1):
            pair = (i, chosen[i][-1], chosen[i + 1][0])
            if pair in needed:
                needed.discard(pair)
                remaining[i][pair[1]] -= 1
        cover.append(tuple(word for phrase in chosen for word in phrase))
    return cover


def cover_work(skeleton: Skeleton) -> int:
    """Roughly the steps ``junction_cover`` takes: pairs to cover x phrases to choose from."""
    pairs = sum(
        len({p[-1] for p in left.phrases}) * len({p[0] for p in right.phrases})
        for left, right in zip(skeleton, skeleton[1:], strict=False)
    )
    return pairs * sum(len(segment.phrases) for segment in skeleton)


def recognizer_phrases(skeletons: Iterable[Skeleton], source: str | None = None) -> list[str]:
    """The phrase list for Vosk: every slot phrase alone (fragments, since people pause), every
    single-part command, and a junction cover of every multi-part command shape."""
    phrases: dict[str, None] = {}
    skeletons = list(skeletons)
    work = sum(cover_work(s) for s in skeletons if len(s) > 1)
    if work > MAX_COVER_WORK:
        widest = max(skeletons, key=cover_work)
        slots = " ".join(f"<@{s.slot}>({len(s.phrases)})" if s.slot else f"({len(s.phrases)} words)"
                         for s in widest)
        raise GrammarError(
            f"the command shapes join too many phrases to cover ({work} steps, limit "
            f"{MAX_COVER_WORK}; widest: {slots}): use fewer synonyms per slot",
            source=source,
        )
    for skeleton in skeletons:
        for segment in skeleton:
            if segment.slot is not None or len(skeleton) == 1:
                phrases.update((" ".join(p), None) for p in segment.phrases)
    for skeleton in skeletons:
        if len(skeleton) > 1:
            phrases.update((" ".join(p), None) for p in junction_cover(skeleton))
    return list(phrases)

