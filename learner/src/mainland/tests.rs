//! The mainland's unit tests: operators and scoring by hand.

use super::breed::*;
use super::evaluate::*;
use super::*;
use crate::config::Crossover;
use policies::PolicySpec;

/// By hand: team A has played 6 episodes (adjusted mean 100), B 3 (80), C none. On this
/// generation's seeds they score 110, 95 and 120: the seeds are 12.5 easier than before
/// (A +10, B +15), so C's 120 counts 107.5, still above A's 99.17 and B's 81.25; ranked
/// by the plain mean C (120) tops A (103.3) by more.
#[test]
fn paired_ranking_takes_the_seeds_difficulty_off() {
    let score = |episodes: usize, mean: f64| Score {
        fitness_sum: mean * episodes as f64,
        visited_sum: 0.0,
        episodes,
        adjusted_sum: mean * episodes as f64,
    };
    let mut scores = vec![score(6, 100.0), score(3, 80.0), Score::default()];
    let fitness = [110.0, 95.0, 120.0];
    let d = seed_difficulty(&scores, &fitness);
    assert_eq!(d, 12.5);
    for (sc, &f) in scores.iter_mut().zip(&fitness) {
        sc.fitness_sum += f * 3.0;
        sc.adjusted_sum += (f - d) * 3.0;
        sc.episodes += 3;
    }
    let paired: Vec<f64> = scores.iter().map(|s| s.ranked(Ranking::Paired)).collect();
    let want = [
        (600.0 + 97.5 * 3.0) / 9.0,
        (240.0 + 82.5 * 3.0) / 6.0,
        107.5,
    ];
    for (got, want) in paired.iter().zip(want) {
        assert!((got - want).abs() < 1e-9, "{paired:?}");
    }
    let mean: Vec<f64> = scores.iter().map(|s| s.ranked(Ranking::Mean)).collect();
    assert!((mean[0] - (600.0 + 330.0) / 9.0).abs() < 1e-9);
    assert_eq!(mean[2], 120.0);
    assert_eq!(seed_difficulty(&[Score::default()], &[50.0]), 0.0);
}

/// Eq. 2 both ways, by hand. Teams (rovers, drones, comms) = (2, 1, 1) scoring 10 and
/// (1, 0, 3) scoring 4. "team": rover (2 x 10 + 1 x 4) / 3 = 8, drone 10 / 1 = 10, comms
/// (10 + 3 x 4) / 4 = 5.5. "credit": the credits averaged over the two teams.
#[test]
fn species_fitness_by_hand() {
    let comps = [TeamSpec::new(2, 1, 1), TeamSpec::new(1, 0, 3)];
    let phi = [10.0, 4.0];
    let credit = [[12.0, 3.0, 10.0], [4.0, 0.0, 2.0]];
    assert_eq!(
        species_fitness(SpeciesFitness::Team, &comps, &phi, &credit),
        [8.0, 10.0, 5.5]
    );
    assert_eq!(
        species_fitness(SpeciesFitness::Credit, &comps, &phi, &credit),
        [8.0, 1.5, 6.0]
    );
    // A species in no team sees the mean team fitness: no push either way.
    let only_rovers = [TeamSpec::new(3, 0, 0), TeamSpec::new(2, 0, 0)];
    assert_eq!(
        species_fitness(SpeciesFitness::Team, &only_rovers, &[6.0, 2.0], &credit),
        [(18.0 + 4.0) / 5.0, 4.0, 4.0]
    );
}

fn pool() -> (Vec<Policy>, Team, Team) {
    let scenario = Scenario::load("loose").unwrap();
    let mut noise = Noise::new(1);
    let mut pool = Vec::new();
    let mut make = |s: Species| {
        pool.push(Policy::new(
            PolicySpec::for_scenario(&scenario, s, &[4]),
            &mut noise,
        ));
        (s, pool.len() - 1)
    };
    // The selected team: 2 rovers, 1 drone, 1 comms; the elite: 1 rover, 2 comms and no
    // drone. Rovers and comms see the same observations, so a rover slot could run a comms
    // policy without any shape check noticing: only the species rule keeps them apart.
    let selected = vec![
        make(Species::Rover),
        make(Species::Rover),
        make(Species::Drone),
        make(Species::Comms),
    ];
    let elite = vec![
        make(Species::Rover),
        make(Species::Comms),
        make(Species::Comms),
    ];
    (pool, selected, elite)
}

/// The child of `selected` and `elite` from seed `seed`, on a copy of `pool0`, and that pool.
fn child_of(
    (pool0, selected, elite): (&[Policy], &Team, &Team),
    islands: &PerSpecies<Vec<Policy>>,
    cfg: &TrainConfig,
    seed: u64,
) -> (Team, Vec<Policy>) {
    let mut pool = pool0.to_vec();
    let child = offspring(
        selected,
        elite,
        &mut pool,
        islands,
        cfg,
        &mut Noise::new(seed),
    );
    (child, pool)
}

/// docs/LEARNER.md's crossover: the child is the selected team with one slot holding a whole
/// policy of the same species taken from the elite (or itself, when the elite has none of
/// that species), and one slot a mutated copy of what was there; species never change.
#[test]
fn crossover_swaps_whole_same_species_policies() {
    let (pool0, selected, elite) = pool();
    let mut cfg = TrainConfig::default();
    cfg.mainland.crossover = Crossover::Swap;
    let mut swaps = 0;
    let mut swapped = PerSpecies::from_fn(|_| 0);
    for seed in 0..200 {
        let (child, pool) = child_of(
            (&pool0, &selected, &elite),
            &PerSpecies::default(),
            &cfg,
            seed,
        );
        assert_eq!(child.len(), selected.len());
        assert_eq!(
            pool.len(),
            pool0.len() + 1,
            "one new policy: the mutated one"
        );
        let mutated = pool.len() - 1;
        let mut from_elite = 0;
        for (slot, (&(s, p), &(s0, p0))) in child.iter().zip(&selected).enumerate() {
            assert_eq!(s, s0, "slot {slot} changed species");
            assert_eq!(pool[p].spec.species, s);
            if p == mutated {
                continue;
            }
            if p != p0 {
                assert!(
                    elite.iter().any(|&(es, ep)| es == s && ep == p),
                    "slot {slot} holds a policy that is neither its own nor an elite's"
                );
                // Whole: bit for bit the elite's policy.
                assert_eq!(pool[p], pool0[p]);
                from_elite += 1;
                swapped[s] += 1;
            }
        }
        assert!(from_elite <= 1, "one swap per child");
        swaps += from_elite;
    }
    assert!(swaps > 50, "swaps happen: {swaps} of 200");
    // Both species the elite has take part; the drone, which it lacks, never swaps.
    assert!(
        swapped[Species::Rover] > 10 && swapped[Species::Comms] > 10,
        "{swapped:?}"
    );
    assert_eq!(swapped[Species::Drone], 0);
}

/// P(the winner of a tournament of `size` teams drawn with replacement among `n` distinct
/// ones has rank `r`), ranks counted from 0 for the best: P(rank <= r) = 1 - (1 - (r+1)/n)^size.
fn rank_probability(r: usize, n: usize, size: i32) -> f64 {
    let at_most = |r: usize| 1.0 - (1.0 - r as f64 / n as f64).powi(size);
    at_most(r + 1) - at_most(r)
}

/// The largest deviation of `counts` from their expectations under probabilities `p`, in
/// standard deviations of each binomial count.
fn worst_sd(counts: &[usize], p: &[f64]) -> f64 {
    let draws = counts.iter().sum::<usize>() as f64;
    counts
        .iter()
        .zip(p)
        .map(|(&c, &p)| (c as f64 - draws * p).abs() / (draws * p * (1.0 - p)).sqrt())
        .fold(0.0, f64::max)
}

/// Ranks from 0 for the best, counted directly (not through `rank`): how many score higher.
fn ranks(ranking: &[f64]) -> Vec<usize> {
    ranking
        .iter()
        .map(|&x| ranking.iter().filter(|&&y| y > x).count())
        .collect()
}

/// A ranking of distinct values out of index order, so that choosing by index instead of by
/// fitness shows.
fn shuffled_ranking(n: usize) -> Vec<f64> {
    (0..n).map(|i| ((i * 7) % n) as f64 + 0.5).collect()
}

/// The counts are checked against size 3 and, to show the test can tell them apart, against
/// sizes 2 and 4, which must lie far outside the tolerance.
fn assert_tournaments_of_three(counts: &[usize]) {
    let n = counts.len();
    let p = |size| {
        (0..n)
            .map(|r| rank_probability(r, n, size))
            .collect::<Vec<_>>()
    };
    let sd = worst_sd(counts, &p(3));
    assert!(
        sd < 5.0,
        "winners' ranks {counts:?} are {sd:.1} sd off size 3"
    );
    for size in [2, 4] {
        let sd = worst_sd(counts, &p(size));
        assert!(
            sd > 10.0,
            "{counts:?} cannot tell size {size} from 3 ({sd:.1} sd)"
        );
    }
}

/// docs/LEARNER.md's tournament selection, size 3: over many tournaments on a shuffled ranking,
/// the winners' ranks follow the exact distribution of the best of 3 draws with replacement.
#[test]
fn tournaments_of_three_pick_ranks_with_their_exact_probabilities() {
    let n = 8;
    let ranking = shuffled_ranking(n);
    let rank_of = ranks(&ranking);
    let mut noise = Noise::new(17);
    let mut counts = vec![0usize; n];
    for _ in 0..60_000 {
        counts[rank_of[tournament(&ranking, 3, &mut noise)]] += 1;
    }
    assert_tournaments_of_three(&counts);
}

/// One tournament exactly: it draws `size` indices from the noise and nothing more, the best
/// of them wins, and among equals the lowest index does.
#[test]
fn a_tournament_is_won_by_the_best_of_its_draws_and_ties_go_to_the_lower_index() {
    let n = 8;
    let ranking = shuffled_ranking(n);
    let level = vec![1.0; n];
    for seed in 0..200 {
        let mut replay = Noise::new(seed);
        let drawn: Vec<usize> = (0..3).map(|_| replay.below(n)).collect();
        let mut noise = Noise::new(seed);
        let w = tournament(&ranking, 3, &mut noise);
        assert!(drawn.contains(&w), "{w} was not drawn: {drawn:?}");
        assert!(drawn.iter().all(|&d| ranking[d] <= ranking[w]));
        assert_eq!(noise.below(1 << 30), replay.below(1 << 30), "three draws");
        let w = tournament(&level, 3, &mut Noise::new(seed));
        assert_eq!(w, *drawn.iter().min().unwrap(), "ties: the lower index");
    }
}

/// Ten teams of six distinct policies each (3 rovers, 2 drones, 1 comms), ranked out of index
/// order, scored on two episodes each.
fn generation() -> (Vec<Policy>, Vec<Team>, Vec<Score>, Vec<f64>) {
    let scenario = Scenario::load("loose").unwrap();
    let mut noise = Noise::new(2);
    let mut pool = Vec::new();
    let mut teams = Vec::new();
    let layout = [
        Species::Rover,
        Species::Rover,
        Species::Rover,
        Species::Drone,
        Species::Drone,
        Species::Comms,
    ];
    for _ in 0..10 {
        let team: Team = layout
            .iter()
            .map(|&s| {
                let spec = PolicySpec::for_scenario(&scenario, s, &[2]);
                pool.push(Policy::new(spec, &mut noise));
                (s, pool.len() - 1)
            })
            .collect();
        teams.push(team);
    }
    let ranking = shuffled_ranking(teams.len());
    let scores = ranking
        .iter()
        .enumerate()
        .map(|(i, &f)| Score {
            fitness_sum: 2.0 * f,
            visited_sum: i as f64 / 10.0,
            episodes: 2,
            adjusted_sum: 2.0 * f,
        })
        .collect();
    (pool, teams, scores, ranking)
}

/// docs/LEARNER.md's generation step: the top e teams pass into the next generation unchanged
/// (the same members holding the same policies, their scores kept), and every other team is
/// a child of a tournament winner (at most two slots changed: one swapped from an elite team,
/// one mutated). Over many generations the winners' ranks follow tournaments of size 3, the
/// configured default.
#[test]
fn the_top_teams_pass_unchanged_and_the_rest_are_children_of_tournament_winners() {
    let (pool0, teams, scores, ranking) = generation();
    let mut cfg = TrainConfig::default();
    cfg.mainland.teams = teams.len();
    let n_elite = 2;
    let rank_of = ranks(&ranking);
    let order: Vec<usize> = (0..teams.len())
        .map(|r| rank_of.iter().position(|&x| x == r).unwrap())
        .collect();
    let elite_policies: Vec<usize> = order[..n_elite]
        .iter()
        .flat_map(|&t| teams[t].iter().map(|&(_, p)| p))
        .collect();
    let mut counts = vec![0usize; teams.len()];
    for seed in 0..3000 {
        let mut pool = pool0.clone();
        let (next, next_scores) = next_generation(
            &teams,
            &scores,
            &ranking,
            n_elite,
            &mut pool,
            &PerSpecies::default(),
            &cfg,
            &mut Noise::new(seed),
        );
        assert_eq!(next.len(), teams.len());
        assert_eq!(pool[..pool0.len()], pool0[..], "no policy changed in place");
        for k in 0..n_elite {
            assert_eq!(next[k], teams[order[k]], "elite {k} changed");
            assert_eq!(next_scores[k], scores[order[k]], "elite {k} lost its score");
        }
        for (child, score) in next[n_elite..].iter().zip(&next_scores[n_elite..]) {
            assert_eq!(*score, Score::default(), "a child starts unscored");
            let same = |t: &Team| child.iter().zip(t).filter(|(a, b)| a == b).count();
            let parents: Vec<usize> = (0..teams.len())
                .filter(|&t| same(&teams[t]) >= child.len() - 2)
                .collect();
            assert_eq!(parents.len(), 1, "{child:?}");
            let parent = &teams[parents[0]];
            for (&(s, p), &(s0, p0)) in child.iter().zip(parent) {
                assert_eq!(s, s0, "a slot changed species");
                assert!(
                    p == p0 || p >= pool0.len() || elite_policies.contains(&p),
                    "a slot took a policy from a team that is not an elite"
                );
            }
            counts[rank_of[parents[0]]] += 1;
        }
    }
    assert_tournaments_of_three(&counts);
}

/// Species are drawn from mu in `Species::ALL` order (rover, drone, comms): over many draws
/// each count lies within 5 sd of its expectation; uniform draws, or mu read in another order,
/// would miss by far more.
#[test]
fn species_are_drawn_in_proportion_to_mu() {
    let mu = [0.5, 0.3, 0.2];
    let mut noise = Noise::new(23);
    let mut counts = [0usize; 3];
    for _ in 0..30_000 {
        counts[sample_species(&mu, &mut noise).index()] += 1;
    }
    let sd = worst_sd(&counts, &mu);
    assert!(sd < 5.0, "{counts:?} is {sd:.1} sd off mu {mu:?}");
    for wrong in [[1.0 / 3.0; 3], [0.2, 0.3, 0.5], [0.3, 0.5, 0.2]] {
        let sd = worst_sd(&counts, &wrong);
        assert!(
            sd > 10.0,
            "{counts:?} cannot tell mu from {wrong:?} ({sd:.1} sd)"
        );
    }
    // A species of weight 0 is never drawn.
    for (k, s) in Species::ALL.into_iter().enumerate() {
        let mut only = [0.0; 3];
        only[k] = 1.0;
        assert!((0..1000).all(|_| sample_species(&only, &mut noise) == s));
    }
}

/// Migration: the mutated slot takes a policy of its species from the island, whole.
#[test]
fn migration_brings_island_policies_into_a_child() {
    let (pool0, selected, elite) = pool();
    let scenario = Scenario::load("loose").unwrap();
    let islands = PerSpecies::from_fn(|s| {
        vec![Policy::new(
            PolicySpec::for_scenario(&scenario, s, &[4]),
            &mut Noise::new(50 + s.index() as u64),
        )]
    });
    let mut cfg = TrainConfig::default();
    cfg.mainland.island_migration = 1.0;
    for seed in 0..20 {
        let (child, pool) = child_of((&pool0, &selected, &elite), &islands, &cfg, seed);
        let (s, p) = *child.iter().find(|&&(_, p)| p == pool.len() - 1).unwrap();
        assert_eq!(pool[p], islands[s][0], "the island's policy, unmutated");
    }
}

/// The first version's crossover mixes neurons instead: the crossed slot holds a new policy.
#[test]
fn neuron_crossover_makes_a_new_policy() {
    let (pool0, selected, elite) = pool();
    let mut cfg = TrainConfig::default();
    cfg.mainland.crossover = Crossover::Neuron;
    let (child, pool) = child_of((&pool0, &selected, &elite), &PerSpecies::default(), &cfg, 3);
    assert_eq!(
        pool.len(),
        pool0.len() + 2,
        "a mixed policy and a mutated one"
    );
    assert!(child.iter().any(|&(_, p)| p >= pool0.len()));
}

/// `mainland.species_move`: a moved child keeps its size, stays grouped by species, and the
/// moved slot holds a policy of its new species, the elite's when it has one (comms, rovers)
/// and the island's otherwise (the elite has no drone); at 0 no child ever moves.
#[test]
fn a_species_move_changes_one_slot_to_another_species_policy() {
    let (pool0, selected, elite) = pool();
    let scenario = Scenario::load("loose").unwrap();
    let island_drone = Policy::new(
        PolicySpec::for_scenario(&scenario, Species::Drone, &[4]),
        &mut Noise::new(77),
    );
    let islands = PerSpecies([vec![], vec![island_drone.clone()], vec![]]);
    let count = |t: &Team, s: Species| t.iter().filter(|(x, _)| *x == s).count();
    let mut cfg = TrainConfig::default();
    let (mut moved, mut to) = (0, PerSpecies::from_fn(|_| 0));
    for (p_move, seeds) in [(0.0f32, 0..100u64), (1.0, 100..300)] {
        cfg.mainland.species_move = p_move;
        for seed in seeds {
            let (child, pool) = child_of((&pool0, &selected, &elite), &islands, &cfg, seed);
            assert_eq!(child.len(), selected.len());
            let order: Vec<usize> = child.iter().map(|(s, _)| s.index()).collect();
            assert!(order.is_sorted(), "not grouped by species: {order:?}");
            for &(s, p) in &child {
                assert_eq!(pool[p].spec.species, s);
            }
            let changed: Vec<Species> = Species::ALL
                .into_iter()
                .filter(|&s| count(&child, s) > count(&selected, s))
                .collect();
            if p_move == 0.0 {
                assert!(changed.is_empty(), "seed {seed}: moved at probability 0");
                continue;
            }
            assert_eq!(changed.len(), 1, "seed {seed}: one slot moves");
            let s = changed[0];
            to[s] += 1;
            moved += 1;
            let gained = child.iter().filter(|(x, _)| *x == s).map(|&(_, p)| p);
            if s == Species::Drone {
                assert!(
                    gained.clone().any(|p| pool[p] == island_drone),
                    "a drone from the island"
                );
            } else {
                assert!(
                    gained
                        .clone()
                        .any(|p| elite.iter().any(|&(es, ep)| es == s && ep == p)),
                    "a {s} from the elite"
                );
            }
        }
    }
    assert_eq!(moved, 200);
    assert!(Species::ALL.iter().all(|&s| to[s] > 20), "{to:?}");
}

/// `mainland.refine_fill = "mutated-elites"`: each species' refined population is its elite
/// policies, then mutated copies of them in turn, never a crossover of non-elite ones.
#[test]
fn refinement_fills_from_mutated_elite_copies() {
    let (pool, selected, elite) = pool();
    let teams = vec![elite.clone(), selected.clone()];
    let mut cfg = TrainConfig::default();
    cfg.mainland.refine_fill = crate::config::RefineFill::MutatedElites;
    cfg.islands.mutation_prob = 1.0;
    let out = refine(&teams, &[0, 1], 1, &pool, 5, &cfg, &mut Noise::new(3));
    // The elite team holds one rover (pool 4) and two comms (5, 6).
    let rovers = &out[Species::Rover];
    assert_eq!(rovers.len(), 5);
    assert_eq!(rovers[0], pool[4]);
    for m in &rovers[1..] {
        assert_ne!(*m, pool[4], "a mutated copy");
        assert_eq!(m.spec, pool[4].spec);
        let near = m.actor.layers[0].w.iter().zip(&pool[4].actor.layers[0].w);
        assert!(near.map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max) < 1.0);
    }
    let comms = &out[Species::Comms];
    assert_eq!((&comms[0], &comms[1]), (&pool[5], &pool[6]));
    // In turn: copies of 5, 6, 5.
    let dist = |a: &Policy, b: &Policy| -> f32 {
        a.actor.layers[0]
            .w
            .iter()
            .zip(&b.actor.layers[0].w)
            .map(|(x, y)| (x - y).abs())
            .sum()
    };
    for (k, m) in comms[2..].iter().enumerate() {
        let parent = &pool[5 + k % 2];
        let other = &pool[5 + (k + 1) % 2];
        assert!(
            dist(m, parent) < dist(m, other),
            "copy {k} is of its parent"
        );
    }
    // The elite has no drone: the selected team's drone is crossed with itself as before.
    assert_eq!(out[Species::Drone].len(), 5);
    // The default, crossover, fills past the elites with crossovers of the other teams'.
    cfg.mainland.refine_fill = crate::config::RefineFill::Crossover;
    let plain = refine(&teams, &[0, 1], 1, &pool, 5, &cfg, &mut Noise::new(3));
    assert_eq!(plain[Species::Rover][0], pool[4]);
    let crossed = &plain[Species::Rover][1];
    assert!(dist(crossed, &pool[0]).min(dist(crossed, &pool[1])) < dist(crossed, &pool[4]));
}
